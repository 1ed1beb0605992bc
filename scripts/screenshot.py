"""Screenshot dashboard pages of a store in headless Chromium (for the docs).

    python scripts/screenshot.py STORE OUT.png /poincare [--select STUDY] [--height 3000]

Starts the app on a free port, optionally ticks the runs of STUDY on the Runs page, opens the page and
saves a PNG.  Needs Debian's chromium and chromium-driver.
"""
import argparse
import socket
import threading
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from werkzeug.serving import make_server

from dashboard.app import create_app


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("store")
    ap.add_argument("out")
    ap.add_argument("page")
    ap.add_argument("--select", help="tick the runs of this study first")
    ap.add_argument("--wait", type=float, default=6.0)
    ap.add_argument("--height", type=int, default=1000, help="window height in pixels (a long page: 3000)")
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = make_server("127.0.0.1", port, create_app(args.store).server, threaded=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for flag in ("--no-sandbox", "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--window-size=1300,{args.height}"):
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    base = f"http://127.0.0.1:{port}"
    try:
        if args.select:
            driver.get(base + "/")
            time.sleep(args.wait)
            driver.execute_script(f"""
                const rows = Array.from(document.querySelectorAll('#runs-table tbody tr')).slice(1);
                rows.forEach((r, i) => {{ if (r.innerText.trim().split(/\\s+/)[0] === '{args.select}')
                    document.querySelectorAll('#runs-table tbody tr input[type=checkbox]')[i].click(); }});""")
            time.sleep(1)
            link = driver.find_element("css selector", f"a[href='{args.page}']")
            link.click()
        else:
            driver.get(base + args.page)
        time.sleep(args.wait)
        driver.save_screenshot(args.out)
    finally:
        driver.quit()
        server.shutdown()


if __name__ == "__main__":
    main()
