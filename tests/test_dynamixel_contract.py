"""The Dynamixel driver passes the driver contract on both Mini-Hubo variants (emulated bus + MuJoCo)."""

import pytest

from driver_contract import CHECKS
from dynamixel_cases import CASES


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__.removeprefix("check_"))
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_dynamixel_driver_contract(case, check):
    check(case)
