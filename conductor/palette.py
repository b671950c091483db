"""The recording's colors, shared by the dashboards and the 3D robot view.

Orange for plans and references, blue for what the estimator measures, green
for simulator ground truth; the feet left blue, right purple.
"""

from __future__ import annotations

Color = tuple[int, int, int]

PLANNED: Color = (230, 126, 34)
MEASURED: Color = (41, 128, 185)
TRUTH: Color = (39, 174, 96)
PLANNED_RIGHT: Color = (241, 196, 15)
MEASURED_RIGHT: Color = (142, 68, 173)
LATENESS: Color = (192, 57, 43)
ZMP_POINT: Color = (231, 76, 60)
LEFT_FOOT: Color = (52, 152, 219)
RIGHT_FOOT: Color = (155, 89, 182)
SUPPORT: Color = (149, 165, 166)
#: The robot's links in the 3D view.
LINK: Color = (189, 195, 199)
#: Ground-reaction force arrows.
FORCE: Color = (46, 204, 113)
