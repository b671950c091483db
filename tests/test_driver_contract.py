"""Every driver passes the same contract: reads, units, writes, limits, e-stop."""

import pytest
from contract_cases import CASES
from driver_contract import CHECKS


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__.removeprefix("check_"))
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_driver_contract(case, check):
    check(case)
