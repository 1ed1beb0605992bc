"""The jobs page in headless Chromium, with a real worker (`threebody serve`) on a real store: a study
submitted from the page is queued, cancelled from the page, submitted again and run by the worker into
a stored run; a study with an error is refused with the schema's one-line message.  Every wait is
for the state it asserts."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import requests
from engine.store import Store

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def page(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    with dashboard_in_chromium(store) as driver:
        driver.store = store
        yield driver


def table_text(driver) -> str:
    return driver.execute_script("const t = document.getElementById('jobs-table'); return t ? t.innerText : '';")


def test_a_study_submitted_from_the_page_is_cancelled_then_run_by_the_worker(page):
    page.get(page.base + "/jobs")
    wait_for(page, "return document.getElementById('jobs-study') !== null")
    page.find_element(By.ID, "jobs-submit").click()
    assert "queued as request" in wait_for(page, "const e = document.getElementById('jobs-queued'); return e && e.innerText;")
    wait_for(page, "return document.getElementById('jobs-table').innerText.includes('queued')")
    (first,) = requests.all_requests(page.store)
    assert first.origin == "dashboard: jobs page" and first.label == "explore"
    page.find_element(By.CSS_SELECTOR, "#jobs-table input[type=radio]").click()
    page.find_element(By.ID, "jobs-cancel").click()
    assert "cancelled" in wait_for(page, "const e = document.getElementById('jobs-cancelled'); return e && e.innerText;")
    assert requests.read(page.store, first.id).state == "cancelled"
    wait_for(page, "return document.getElementById('jobs-table').innerText.includes('cancelled')")

    page.find_element(By.ID, "jobs-submit").click()
    wait_for(page, "return document.getElementById('jobs-table').innerText.includes('queued')")
    checked = wait_for(page, """const rows = [...document.querySelectorAll('#jobs-table tr')].filter(r => r.querySelector('input'));
        return rows.length == 2 && rows.map(r => r.querySelector('input').checked);""")
    assert checked == [False, True]  # the selection followed the cancelled request down, under the new one
    worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(page.store)], cwd=ROOT)
    try:
        wait_for(page, "return document.getElementById('jobs-table').innerText.includes('done')", timeout=180)
    finally:
        worker.terminate()
        worker.wait(60)
    if os.environ.get("THREEBODY_SCREENSHOTS"):
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "jobs.png"))
    second = requests.all_requests(page.store)[-1]
    assert second.state == "done" and second.run in table_text(page) and "100%" in table_text(page)
    cat = Store(page.store).catalogue()
    assert list(cat.label) == ["explore"] and cat.status.iloc[0] == "complete"
    assert severe_console_errors(page) == []


def test_a_study_with_an_error_is_refused_with_its_one_line_message(page):
    page.get(page.base + "/jobs")
    box = wait_for(page, "return document.getElementById('jobs-study');")
    box.send_keys(Keys.CONTROL, Keys.END)
    box.send_keys("bogus = 1\n")
    page.find_element(By.ID, "jobs-submit").click()
    refused = wait_for(page, "const e = document.getElementById('jobs-refused'); return e && e.innerText;")
    assert refused.startswith("refused: request: [observe] msd.bogus: unknown key")
    assert requests.all_requests(page.store) == []
