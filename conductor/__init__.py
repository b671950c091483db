"""Conductor: a hardware-abstraction framework for humanoid robots.

The same algorithm modules run on a simulated robot (MuJoCo, PyBullet), on
Mini-Hubo's Dynamixel bus and on the Hubo CAN boards; only the driver changes.
"""

__version__ = "0.1.0"
