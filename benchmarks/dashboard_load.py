"""Time the dashboard's pages on a store in headless Chromium (for the million-cell run of
``threebody bench --end-to-end --keep DIR``):

    python -m benchmarks.dashboard_load DIR [--run STUDY/RUN_ID] [--screenshots FOLDER]

For each page: seconds from navigation until its graph holds data (or the runs table its rows), with a
cold table cache (a fresh server per page) and again warm.  Needs chromium and chromedriver.
"""
from __future__ import annotations

import argparse
import shutil
import threading
import time
from pathlib import Path

PAGES = {"runs": ("/", "return document.querySelectorAll('#runs-table tbody tr').length > 1"),
         "phase map": ("/phase-map", "const e = document.querySelector('#pm-graph .js-plotly-plot');"
                                     "return e && e.data && e.data.length > 0 && e.data[0].type === 'heatmap'"),
         "alpha(E), D(E)": ("/alpha-energy", "const e = document.querySelector('#alpha-graph .js-plotly-plot');"
                                             "return e && e.data && e.data.length > 0 && e.data[0].type === 'scattergl'")}


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or shutil.which("chromium-browser")
    for flag in ("--no-sandbox", "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage", "--window-size=1300,1000"):
        opts.add_argument(flag)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)


def serve(store: str):
    from werkzeug.serving import make_server

    from dashboard import data
    from dashboard.app import create_app

    data._read.cache_clear()
    server = make_server("127.0.0.1", 0, create_app(store).server, threaded=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_port}"


def load(driver, url: str, ready: str, timeout: float = 120.0) -> float:
    t = time.perf_counter()
    driver.get(url)
    while time.perf_counter() - t < timeout:
        try:
            if driver.execute_script(ready):
                return time.perf_counter() - t
        except Exception:
            pass
        time.sleep(0.05)
    raise TimeoutError(url)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store")
    ap.add_argument("--run", help="STUDY/RUN_ID to show (default: the latest run with a summary)")
    ap.add_argument("--screenshots", help="write a PNG of each page here")
    args = ap.parse_args(argv)
    driver = browser()
    try:
        for name, (path, ready) in PAGES.items():
            server, base = serve(args.store)
            driver.get(base + "/")
            if args.run:  # the session's selection, as the Runs page sets it
                driver.execute_script(f"window.sessionStorage.setItem('selected-runs', JSON.stringify({{'data': ['{args.run}']}}))")
            cold = load(driver, base + path, ready)
            warm = load(driver, base + path, ready)
            if args.screenshots:
                time.sleep(1.0)
                driver.save_screenshot(str(Path(args.screenshots) / f"{path.strip('/') or 'runs'}.png"))
            print(f"{name:16s} cold {cold:6.2f} s   warm {warm:6.2f} s")
            server.shutdown()
    finally:
        driver.quit()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
