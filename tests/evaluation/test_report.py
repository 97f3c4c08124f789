"""The static evaluation report: its HTML parsed, then opened from disk in a real Chromium, the
table's figures read off the page and checked against results.json."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np

from cerlp_vln.cli import main
from cerlp_vln.evaluation.report import BARN_COLUMNS, VLN_COLUMNS, format_cell
from tests.app.test_episode_picture import write_logged_episode
from tests.conftest import offline


class Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []
        self.rows: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("a", "img"):
            self.links.append(a.get("href") or a.get("src"))
        if tag == "tr" and "data-group" in a:
            self.rows.append(a["data-group"])


def parse(page: Path) -> Links:
    p = Links()
    p.feed(page.read_text())
    return p


def table_on_page(browser, page_path: Path, screenshot: Path) -> dict[str, dict[str, str]]:
    """{row name: {figure key: text}} as Chromium shows the report; saves a screenshot."""
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    offline(page)
    page.goto(page_path.resolve().as_uri())
    rows = page.eval_on_selector_all(
        "table#summary tbody tr",
        "rs => rs.map(r => [r.dataset.group, Object.fromEntries(Array.from(r.querySelectorAll('td[data-key]'))"
        ".map(c => [c.dataset.key, c.textContent.trim()]))])")
    broken = page.eval_on_selector_all("img", "is => is.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src)")
    assert broken == [], f"images that do not load: {broken}"
    page.screenshot(path=str(screenshot), full_page=True)
    page.close()
    return dict(rows)


def expected(summary: dict, columns) -> dict[str, str]:
    return {key: format_cell(summary.get(key), fmt) for key, _, fmt in columns}


def test_vln_report_in_chromium_matches_the_json(tmp_path, browser, capsys):
    logs = tmp_path / "logs"
    write_logged_episode(logs / "a.rrd", room_seed=17)
    write_logged_episode(logs / "b.rrd", room_seed=18, n=20)
    (logs / "b.png").unlink()     # an older log without its picture: the report draws it
    rep = tmp_path / "report"
    assert main(["eval", "vln", "--logs", str(logs), "--report", str(rep)]) == 0
    assert f"report: {rep / 'index.html'}" in capsys.readouterr().out
    results = json.loads((rep / "results.json").read_text())
    s = results["summary"]
    parsed = parse(rep / "index.html")
    assert parsed.rows == ["all", "robot dmr1", "target chair"]
    for link in parsed.links:                       # every link and image resolves from the report's folder
        assert (rep / link).is_file(), link
    assert sum(link.endswith(".rrd") for link in parsed.links) == 2
    assert sum(link.endswith(".png") and "logs/" in link for link in parsed.links) >= 2
    shown = table_on_page(browser, rep / "index.html", tmp_path / "report.png")
    assert shown["all"] == expected(s, VLN_COLUMNS)
    assert shown["robot dmr1"] == expected(s["per_robot"]["dmr1"], VLN_COLUMNS)
    assert shown["target chair"] == expected(s["per_target"]["chair"], VLN_COLUMNS)
    assert shown["all"]["episodes"] == "2" and shown["all"]["to"] == "100.0%"
    import matplotlib.image as mpimg
    shot = mpimg.imread(tmp_path / "report.png")
    assert shot.shape[0] > 400 and np.std(shot[..., :3]) > 0.05     # a page with pictures, not a blank one


def test_barn_report_in_chromium_matches_the_json(tmp_path, barn_dir, browser, capsys):
    rep = tmp_path / "barn"
    assert main(["eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1-2", "--planner", "dwa",
                 "--report", str(rep)]) == 0
    capsys.readouterr()
    results = json.loads((rep / "results.json").read_text())
    assert len(results["trials"]) == 2
    links = parse(rep / "index.html").links
    assert {"trials/barn_1_run0.png", "trials/barn_2_run0.png", "worlds.png"} <= set(links)
    shown = table_on_page(browser, rep / "index.html", tmp_path / "barn.png")
    assert shown["all"] == expected(results["summary"], BARN_COLUMNS)
    assert shown["robot jackal"] == expected(results["summary"], BARN_COLUMNS)
