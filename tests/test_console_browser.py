"""The operator console in a real headless browser: Debian's chromium and chromedriver, driven by selenium.

Mini-Hubo in MuJoCo on the wall clock (a person's pace), ``scripts/teleop_walk.py``
streaming its state; ``conductor.console.server.Console`` on a free loopback port.
The test does what an operator does: open the page, see the live values change,
walk, stop, e-stop; and checks on the run's log that the robot did so upright.
``.ci/run`` installs the browser; without it the test is skipped, saying so.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable

import numpy as np
import pytest
from teleop_fixtures import KEY, Run, free_port, loopback, tilt_deg

from conductor.console.server import Console

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
#: Flags that keep a headless chromium off the (closed) network.
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")
#: What the robot streams for the console.
INCLUDE = "[time, zmp.*, com.*, imu.*, est.*, plan.*, loop.*, teleop.*]"
#: Wall-clock bound of one wait in the page [s].
WAIT = 60.0

pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="needs Debian's chromium and chromium-driver (apt-get install -y chromium chromium-driver; .ci/run does)")]


@pytest.fixture
def browser(tmp_path):
    """Headless chromium under chromedriver, a new empty profile, closed after the test."""
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def text_until(browser, element: str, predicate: Callable[[str], bool]) -> str:
    """The text of ``#element`` once ``predicate`` holds for it (polled every 0.1 s)."""
    deadline, seen = time.monotonic() + WAIT, ""
    while time.monotonic() < deadline:
        seen = browser.find_element("id", element).text
        if predicate(seen):
            return seen
        time.sleep(0.1)
    pytest.fail(f"#{element} never matched within {WAIT} s; last {seen!r}; log: "
                f"{browser.find_element('id', 'log').text[:500]!r}")


def numbers(text: str) -> list[float]:
    """The numbers of a ``"0.1234, -0.0021"`` cell."""
    return [float(v) for v in text.split(", ")]


def test_an_operator_walks_stops_and_estops_the_robot_from_the_page(tmp_path, observer, browser):
    stream = free_port()
    robot = Run(tmp_path / "run", observer, 300.0, "loop.clock=wall", "stream.enabled=true",
                f"stream.listen=[{loopback(stream)}]", f"stream.include={INCLUDE}")
    with Console("mini_hubo", KEY, [loopback(robot.port)], [loopback(stream)], port=0) as console:
        browser.get(f"{console.url}#key={KEY.decode()}")
        first = float(text_until(browser, "time", lambda s: s not in ("—", "")))
        text_until(browser, "time", lambda s: float(s) > first + 0.5)  # live: the run time moves on
        text_until(browser, "status", lambda s: s == "idle")
        assert text_until(browser, "link", lambda s: s == "streaming")
        for cell in ("zmp", "com", "lfoot", "rfoot", "tilt", "loop", "overrun"):
            assert "—" not in browser.find_element("id", cell).text, cell
        x0 = numbers(browser.find_element("id", "com").text)[0]

        steps = browser.find_element("id", "steps")
        steps.clear()
        steps.send_keys("8")
        browser.find_element("id", "walk").click()
        text_until(browser, "status", lambda s: s == "walking")
        text_until(browser, "com", lambda s: numbers(s)[0] > x0 + 0.05)  # it walks: the CoM moved 5 cm forward

        browser.find_element("id", "stop").click()
        text_until(browser, "status", lambda s: s == "stopping")
        text_until(browser, "status", lambda s: s == "idle")
        assert text_until(browser, "reason", lambda s: s != "—").startswith("stop command console-")
        still = numbers(browser.find_element("id", "com").text)
        time.sleep(1.0)
        assert np.abs(np.subtract(numbers(browser.find_element("id", "com").text), still)).max() < 0.002  # stands

        browser.find_element("id", "estop").click()
        result, log = robot.finish()
    assert result.outcome == "e-stop" and "operator link, command console-" in result.message
    (stop,) = result.summary["algorithms"]["teleop_walking"]["stops"]
    assert stop["steps_kept"] < 8 and log["teleop.walks"].iloc[-1] == 1
    assert tilt_deg(log).max() < 5.0
    assert result.summary["stream"]["published"] > 50
