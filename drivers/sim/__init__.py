"""Simulated tier: MuJoCo and PyBullet physics worlds and the drivers that map them to state variables."""
