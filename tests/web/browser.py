"""The screen's end-to-end harness: `rehab session web` as a real process (the graph behind it) and Debian's
headless Chromium driven by Selenium (rehab_tools.browser; both installed by scripts/bootstrap)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from rehab_tools.browser import chromium  # noqa: F401 - the tests' browser
from rehab_tools.web_process import wait_for_url

ROOT = Path(__file__).resolve().parents[2]
#: where each test's page goes (REHAB_SCREENSHOTS=docs/screenshots refreshes the README's)
SCREENSHOTS = Path(os.environ.get("REHAB_SCREENSHOTS") or ROOT / "out" / "screenshots")


class Screen:
    """`rehab session web` on a free port; `url` once it prints its address."""

    def __init__(self, tmp: Path, db: Path) -> None:
        self.log = tmp / f"screen_{time.monotonic_ns()}.log"
        cmd = [sys.executable, "-m", "rehab_tools.cli", "session", "web", "--port", "0", "--db", str(db),
               "--bags", str(tmp / "bags")]
        self.f = open(self.log, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, stdout=self.f, stderr=subprocess.STDOUT, cwd=tmp, start_new_session=True)
        self.url = wait_for_url(self.log, self.proc).rstrip("/")
        if not self.url:
            raise RuntimeError(f"the screen did not start:\n{self.log.read_text()}")

    def stop(self) -> str:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.f.close()
        return self.log.read_text()




def screenshot(driver, name: str) -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    size = driver.get_window_size()
    height = min(1600, int(driver.execute_script("return document.documentElement.scrollHeight")))
    driver.set_window_size(size["width"], max(size["height"], height))
    try:
        driver.save_screenshot(str(path))
    finally:
        driver.set_window_size(size["width"], size["height"])
    from PIL import Image

    with Image.open(path) as im:      # small files: 256 colours are plenty for a form and a few plots
        im.convert("RGB").quantize(256).save(path, optimize=True)
    return path
