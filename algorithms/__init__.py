"""Algorithm plugins (``conductor_algorithms``): modules that read and write named state variables.

They run unchanged on every tier and never import a driver (the contract is
:class:`conductor.algorithm.Algorithm`). Registered algorithms: ``estimator``
(:mod:`.estimator`), ``posture`` and ``noop`` (:mod:`.posture`), ``walking``
(:mod:`.walking`), ``teleop_walking`` (:mod:`.teleop`), ``avoid_obstacles``
(:mod:`.vision.avoid`, camera-based obstacle avoidance; :mod:`.vision`). The walking stack
behind them is plain functions and dataclasses, after the thesis' chapters:
LIPM (:mod:`.lipm`), reference ZMP (:mod:`.zmp_reference`), preview control
(:mod:`.preview`) and the sine-cycloid (:mod:`.cycloid`), phases
(:mod:`.phases`), swing feet (:mod:`.swing`), leg IK (:mod:`.ik`), footsteps
(:mod:`.footsteps`), the plan (:mod:`.walk_plan`, :mod:`.walk_params`), the
stabilizer (:mod:`.balance`) and the ZMP from F/T sensors (:mod:`.zmp`).
"""
