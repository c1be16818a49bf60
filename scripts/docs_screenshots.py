"""Screenshots of the built documentation site in headless Chromium: docs/site_front_page.png, docs/site_tutorial.png.

    python -m sphinx -W --keep-going -b html docs docs/_build/html && python scripts/docs_screenshots.py

Needs Chromium (Debian: ``apt-get install -y chromium``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = {"site_front_page.png": "index.html", "site_tutorial.png": "auto_examples/getting_started.html"}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--html", type=Path, default=ROOT / "docs" / "_build" / "html", help="the built site")
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="where the PNGs go")
    ap.add_argument("--size", default="1280,1800", help="window width,height [px]")
    args = ap.parse_args(argv)
    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        sys.exit("no Chromium on PATH: apt-get install -y chromium")
    for png, page in PAGES.items():
        src = args.html / page
        if not src.is_file():
            sys.exit(f"{src} does not exist: build the site first (python -m sphinx -b html docs docs/_build/html)")
        out = args.out / png
        cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
               f"--window-size={args.size}", f"--screenshot={out}", src.as_uri()]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
        print(f"{out} ({out.stat().st_size} bytes) <- {src}")


if __name__ == "__main__":
    main()
