"""Where the driver and the emulator find a platform's Hubo CAN board table."""

from __future__ import annotations

from conductor.platform import Platform
from conductor_platforms.hubo_can_boards import HuboCanTable


def board_table(platform: Platform) -> HuboCanTable:
    """``platform.hardware["hubo_can"]``.

    Raises:
        ValueError: the platform has no Hubo CAN table, or its table is not a
            :class:`~conductor_platforms.hubo_can_boards.HuboCanTable`.
    """
    table = platform.hardware.get("hubo_can")
    if table is None:
        raise ValueError(f"platform {platform.name} declares no Hubo CAN board table (hardware['hubo_can'])")
    if not isinstance(table, HuboCanTable):
        raise ValueError(f"platform {platform.name}: hardware['hubo_can'] is a {type(table).__name__}, "
                         "not a HuboCanTable")
    return table
