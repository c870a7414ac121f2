"""A screenshot of the live view on a bundled scenario (the README's picture), in headless Chromium:

    python -m workcell.view.screenshot --scenario s001-2a --state STOP --after-s 1.0 --out docs/img/view-2a.png

Runs ``safeconfirm view --scenario NAME`` as a process, opens the page, waits until the banner has shown the given
state for ``--after-s`` seconds of wall time (the n-th time it enters it with ``--occurrence``), and saves the page.
Needs the test extra (playwright) and Debian's chromium.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FLAGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m workcell.view.screenshot")
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--state", default="STOP")
    ap.add_argument("--occurrence", type=int, default=1)
    ap.add_argument("--after-s", type=float, default=1.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--out", required=True)
    ns = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright
    work = tempfile.mkdtemp()
    proc = subprocess.Popen([sys.executable, "-m", "workcell", "view", "--scenario", ns.scenario, "--port", "0",
                             "--speed", str(ns.speed), "--out", work, "--exit-when-done"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = None
        for line in proc.stdout:
            m = re.search(r"serving (http://\S+)", line)
            if m:
                url = m.group(1)
                break
        if url is None:
            print("the view did not start", file=sys.stderr)
            return 1
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(tempfile.mkdtemp(), executable_path=shutil.which("chromium"),
                                                       args=FLAGS, headless=True,
                                                       viewport={"width": 1500, "height": 950})
            page = ctx.new_page()
            page.goto(url)
            seen, entered, deadline = None, 0, time.monotonic() + 300
            while time.monotonic() < deadline:
                state = page.eval_on_selector("#banner", "e => e.dataset.state")
                if state != seen:
                    seen = state
                    entered += state == ns.state
                    if state == ns.state and entered == ns.occurrence:
                        page.wait_for_timeout(int(ns.after_s * 1000))
                        Path(ns.out).parent.mkdir(parents=True, exist_ok=True)
                        page.screenshot(path=ns.out)
                        print(f"wrote {ns.out}")
                        return 0
                page.wait_for_timeout(50)
            ctx.close()
        print(f"the banner never entered {ns.state} {ns.occurrence} time(s)", file=sys.stderr)
        return 1
    finally:
        proc.terminate()
        proc.wait(10)


if __name__ == "__main__":
    sys.exit(main())
