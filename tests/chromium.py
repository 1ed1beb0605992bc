"""Headless Chromium on a dashboard served from a store, for the browser tests, and what they read off
the live Plotly figures.  Every wait is for the state it asserts, never for a fixed time."""
import os
import shutil
import socket
import threading
import time
from contextlib import contextmanager

import pytest

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def dashboard_in_chromium(store_root):
    """Serve the dashboard on ``store_root`` and drive a headless Chromium at it (``driver.base`` is the
    address); skipped without Chromium, failed in CI."""
    if not (CHROMIUM and CHROMEDRIVER):
        if os.environ.get("CI"):
            pytest.fail("chromium and chromedriver are required in CI (Debian packages chromium chromium-driver)")
        pytest.skip("no chromium/chromedriver")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from werkzeug.serving import make_server

    from dashboard.app import create_app

    app = create_app(store_root)
    port = free_port()
    server = make_server("127.0.0.1", port, app.server, threaded=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--no-sandbox", "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage", "--window-size=1300,1000",
                 "--no-first-run"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    os.environ.setdefault("SE_OFFLINE", "true")
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.base = f"http://127.0.0.1:{port}"
    try:
        yield driver
    finally:
        driver.quit()
        server.shutdown()


def wait_for(driver, script, timeout=30):
    end = time.time() + timeout
    while time.time() < end:
        try:
            value = driver.execute_script(script)
            if value:
                return value
        except Exception:
            pass
        time.sleep(0.25)
    try:
        page = driver.execute_script("return window.location.href.slice(0, 300) + ' | ' + document.body.innerText")[:1500]
    except Exception:
        page = "?"
    raise AssertionError(f"timed out waiting for: {script}\npage: {page}")


def trace_points(driver, graph_id, timeout=30):
    """Number of x values of each plotted trace of a dcc.Graph, read from the live Plotly figure."""
    return wait_for(driver, f"""
        const el = document.querySelector('#{graph_id} .js-plotly-plot');
        if (!el || !el.data || !el.data.length) return null;
        const len = a => a ? (a._inputArray || a).length : 0;  // plotly keeps typed arrays in _inputArray
        return el.data.map(t => t.x ? len(t.x) : len(t.z));""", timeout)


def click_point(driver, graph_id, i):
    """Emit Plotly's click on point i of the graph's first trace, as a mouse click would (with its
    customdata), so the page's clickData callback runs."""
    driver.execute_script(f"""
        const el = document.querySelector('#{graph_id} .js-plotly-plot');
        const t = el.data[0], cd = t.customdata._inputArray || t.customdata;
        el.emit('plotly_click', {{points: [{{curveNumber: 0, pointNumber: {i}, pointIndex: {i}, x: t.x[{i}],
                                             y: t.y[{i}], customdata: cd[{i}], data: t, fullData: el._fullData[0]}}]}});""")


def select_points(driver, graph_id, indices, trace=0):
    """Emit Plotly's selection event for points ``indices`` of a trace, as a box select would (with their
    customdata), so the page's selectedData callback runs."""
    driver.execute_script(f"""
        const el = document.querySelector('#{graph_id} .js-plotly-plot');
        const t = el.data[{trace}], cd = t.customdata._inputArray || t.customdata;
        const xs = Array.from(t.x._inputArray || t.x), ys = Array.from(t.y._inputArray || t.y);
        el.emit('plotly_selected', {{points: {list(indices)}.map(i => ({{curveNumber: {trace}, pointNumber: i,
            pointIndex: i, x: xs[i], y: ys[i], customdata: cd[i], data: t, fullData: el._fullData[{trace}]}}))}});""")


def click_cell(driver, graph_id):
    """Emit Plotly's click on the first cell of a heatmap (its customdata: the cell's group)."""
    driver.execute_script(f"""
        const el = document.querySelector('#{graph_id} .js-plotly-plot');
        const first = x => typeof x === 'number' ? x : first(x._inputArray || x[0]);
        const t = el.data[0];
        el.emit('plotly_click', {{points: [{{curveNumber: 0, pointNumber: [0, 0], customdata: first(t.customdata), data: t,
                                             fullData: el._fullData[0]}}]}});""")


def click_until(driver, click, condition, tries=5):
    """Click (a function) until ``condition`` holds, waiting 3 s after each click: a click that lands while
    the graph is replotted (its export name arrives just after the figure) can be lost."""
    for _ in range(tries):
        click()
        try:
            return wait_for(driver, condition, 3)
        except AssertionError:
            continue
    raise AssertionError(f"{tries} clicks did not give: {condition}")


LOG_DECADES = 30
"""A log axis spanning beyond 10^-30 .. 10^30 was stretched by something placed in the wrong coordinate
(a label at 10^x instead of x: the nu(t_min) scan once reached 10^232), not by data."""


def bad_axes(driver):
    """Every axis of every Plotly figure on the page whose range is not finite, or, on a log axis, has an
    end beyond 10^±LOG_DECADES: [(graph id, axis, range)], [] when all are data-driven."""
    return driver.execute_script(f"""
        const out = [];
        document.querySelectorAll('.js-plotly-plot').forEach(el => {{
            const fl = el._fullLayout; if (!fl) return;
            const id = (el.closest('[id]') || {{}}).id || '?';
            Object.keys(fl).filter(k => /^[xy]axis[0-9]*$/.test(k)).forEach(k => {{
                const ax = fl[k]; if (!ax || !ax.range || ax.visible === false) return;
                const r = ax.range.map(Number);
                const bad = !r.every(Number.isFinite) || (ax.type === 'log' && r.some(v => Math.abs(v) > {LOG_DECADES}));
                if (bad) out.push([id, k, ax.range]);
            }});
        }});
        return out;""")


def severe_console_errors(driver):
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE" and "favicon" not in e["message"]]


