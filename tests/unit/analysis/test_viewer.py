"""The run viewer in a real browser (headless Chromium): the page opens from disk, the slider is
moved (through the page's address, which sets the slider and fires its input event as a drag
does), and what the page shows is checked against the run's Parquet files. One Chromium serves
the module (tests/unit/analysis/browser.py); each test opens its page afresh, then moves it on by its
address's fragment, as a user editing the address does."""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
PAPER = ROOT / "experiments" / "paper"


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("no Chromium on this CI machine: .ci/run installs it from the system's package manager")
    pytest.skip("no Chromium here (apt-get install chromium); CI installs it and runs this test")


@pytest.fixture(scope="module")
def chromium():
    """The module's Chromium (started when a test first needs it)."""
    from tests.unit.analysis.browser import Browser

    b = None

    def get() -> Browser:
        nonlocal b
        if b is None:
            b = Browser(_chromium())
        return b

    yield get
    if b is not None:
        b.close()


@pytest.fixture
def browser(chromium):
    """show(page, fragment) -> the document; the test's first look opens the page afresh."""
    b, seen = chromium(), set()

    def show(page: pathlib.Path, fragment: str) -> str:
        out = b.show(page, fragment, fresh=page not in seen)
        seen.add(page)
        return out

    return show


def _unescape(text: str) -> str:
    return text.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"').replace("&amp;", "&")


def _dom(show, page: pathlib.Path, fragment: str) -> dict:
    out = show(page, fragment)
    m = re.search(r'<pre id="state">(.*?)</pre>', out, re.S)
    assert m, out[-500:]
    return json.loads(_unescape(m.group(1)))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    import cosim

    root = tmp_path_factory.mktemp("view")
    return {
        "lockstep": cosim.run(PAPER / "fig6.toml", out=root / "ls", overrides={"time.duration_s": 120}).path,
        "des": cosim.run(PAPER / "fig6_cosim.toml", out=root / "des", overrides={"time.duration_s": 120}).path,
    }


@pytest.fixture(scope="module")
def des_page(runs, tmp_path_factory):
    """The viewer of the des run, rendered once for the browser tests."""
    from cosim.analysis.view import render

    return render(runs["des"], tmp_path_factory.mktemp("page") / "des.html")[0]


@pytest.mark.slow
def test_positions_shown_at_a_time_are_the_runs(runs, tmp_path, browser):
    from cosim.analysis.view import render

    for name, run in runs.items():
        page, info = render(run, tmp_path / f"{name}.html")
        agents = pd.read_parquet(run / "agents.parquet")
        for t in (0.0, 41.0, 87.0, 120.0):
            state = _dom(browser, page, f"t={t:g}")
            assert state["t"] == t
            truth = agents[agents.t_s == t].sort_values("agent")[["x_m", "y_m"]].to_numpy()
            shown = np.array(state["positions"])
            assert shown.shape == truth.shape and np.abs(shown - truth).max() <= 0.005 + 1e-9, (name, t)
        assert info["bytes"] < 20e6


@pytest.mark.slow
def test_the_perceived_table_and_known_jams_of_a_chosen_agent(runs, des_page, browser):
    run, page = runs["des"], des_page
    pk = pd.read_parquet(run / "packets.parquet")
    ev = pd.read_parquet(run / "events.parquet")
    timeout = json.loads((run / "run.json").read_text())["config"]["receiver"]["entry_timeout_s"]
    for who, t in ((2, 50.0), (5, 80.0), (0, 110.0)):
        state = _dom(browser, page, f"t={t:g}&agent={who}&mode=perceived")
        mine = pk[(pk.dst == who) & pk.admitted & (pk.kind == "beacon") & (pk.t_rx_s <= t) & (pk.t_rx_s > t - timeout)]
        assert state["mode"] == "perceived" and state["links"] == mine.src.nunique(), (who, t)
        known = ev[((ev.kind == "jam_detected") | (ev.kind == "jam_learned")) & (ev.agent == who) & (ev.t_s <= t)]
        assert len(state["known_jams"]) == len(known), (who, t)


@pytest.mark.slow
def test_a_screenshot_of_the_viewer(des_page, tmp_path):
    """The README's picture of the viewer is this screenshot (COSIM_DOC_FIGURES=1 writes it there)."""
    browser = _chromium()
    page = des_page
    shot = tmp_path / "viewer.png"
    subprocess.run([browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    f"--screenshot={shot}", "--window-size=1200,720", f"{page.resolve().as_uri()}#t=60&agent=2"],
                   capture_output=True, timeout=120)
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 30_000  # a drawn page, not a blank one
    if os.environ.get("COSIM_DOC_FIGURES"):
        shutil.copy(shot, ROOT / "docs" / "figures" / "viewer.png")


@pytest.mark.parametrize("name", sorted(p.stem for p in PAPER.glob("*.toml")))
def test_every_paper_configs_run_and_a_sweep_run_renders(name, tmp_path):
    import cosim
    from cosim.analysis.view import view_data

    run = cosim.run(PAPER / f"{name}.toml", out=tmp_path / name, overrides={"time.duration_s": 20})
    d = view_data(run.path)
    assert len(d["frames"]) == len(pd.read_parquet(run.path / "metrics.parquet"))
    assert len(d["pos"][0]) == 2 * d["meta"]["n"] and d["meta"]["engine"] == run.info["engine"]
    path = run.view(tmp_path / f"{name}.html")
    assert path.read_text().count('<script type="application/json" id="data">') == 1


def test_a_sweeps_run_renders_and_the_sweep_folder_points_to_one(tmp_path, capsys):
    from cosim.cli.commands import main
    from cosim.runs.outcomes import execute_run
    from cosim.runs.sweep_file import expand, load_sweep

    sw, base, bp = load_sweep(ROOT / "experiments/sweeps/smoke.toml")
    task = expand(sw, base, bp, tmp_path / "smoke", ["time.duration_s=20", "time.stop_at_rule=false"])[0]
    (tmp_path / "smoke").mkdir()
    (tmp_path / "smoke" / "sweep.json").write_text("{}")
    assert execute_run(task)["status"] == "complete"
    for args, code in ((["view", task.out], 0), (["view", str(tmp_path / "smoke")], 2)):
        try:
            main(args)
            got = 0
        except SystemExit as exc:
            got = exc.code
        out = capsys.readouterr()
        assert got == code, out.err
    assert (pathlib.Path(task.out) / "figures" / "view.html").is_file()
    assert "view one of its runs" in out.err


def test_decimation_keeps_large_runs_small(tmp_path):
    """Frames and stored link frames are capped (the page says so)."""
    import cosim
    from cosim.analysis.view import view_data

    run = cosim.run(PAPER / "fig6.toml", out=tmp_path / "r", overrides={"time.duration_s": 100})
    d = view_data(run.path, max_frames=21, max_link_rows=50)
    assert len(d["frames"]) == 21 and d["frames"][0] == 0.0 and d["frames"][-1] == 100.0
    assert d["meta"]["link_step"] > 1 and sum(len(v) for v in d["links"].values()) <= 50 + 25


@pytest.mark.slow
def test_hovering_an_agent_shows_its_state(runs, des_page, browser):
    run, page = runs["des"], des_page
    agents = pd.read_parquet(run / "agents.parquet")
    for who, t in ((3, 40.0), (6, 95.0)):
        out = browser(page, f"t={t:g}&hover={who}")
        m = re.search(r'<div id="tip"[^>]*>(.*?)</div>', out, re.S)
        assert m and "display: block" in out[m.start():m.start() + 200], out[-800:]
        tip = _unescape(m.group(1))
        row = agents[(agents.t_s == t) & (agents.agent == who)].iloc[0]
        assert f"agent {who}\n" in tip
        assert f"position ({row.x_m:.2f}, {row.y_m:.2f}) m" in tip
        assert f"true neighbours {row.n_neighbors}" in tip and f"table entries {row.n_table}" in tip
        assert f"known jam points {row.known_jams}" in tip


@pytest.mark.slow
def test_a_moving_jammer_is_drawn_where_it_is(tmp_path, browser):
    import cosim
    from cosim.analysis.view import render
    from cosim.models.radio import JammerPath

    r = cosim.run(ROOT / "experiments" / "radio" / "jammer_moving.toml", out=tmp_path / "run",
                  overrides={"time.duration_s": 60})
    page, _ = render(r.path, tmp_path / "page.html")
    path = JammerPath.of(r.config["jammers"][0])
    for t in (0.0, 17.0, 60.0):
        state = _dom(browser, page, f"t={t:g}")
        assert np.abs(np.array(state["jammers"][0]) - path.at(t)).max() <= 0.0005 + 1e-9


@pytest.mark.slow
def test_a_moving_area_is_drawn_where_it_is(tmp_path, browser):
    import cosim
    from cosim.analysis.view import render

    r = cosim.run(PAPER / "fig6.toml", out=tmp_path / "run",
                  overrides={"time.duration_s": 60, "jamming.areas.0.velocity_mps": [0.5, -0.25]})
    page, _ = render(r.path, tmp_path / "page.html")
    for t in (0.0, 33.0, 60.0):
        state = _dom(browser, page, f"t={t:g}")
        assert np.allclose(state["area_offsets"][0], [0.5 * t, -0.25 * t], atol=1e-3)


def test_zoom_pan_and_following_the_swarm(runs, des_page, browser, chromium):
    whole = _dom(browser, des_page, "t=60")["view"]
    zoomed = _dom(browser, des_page, "t=60&zoom=2&cx=100&cy=80")["view"]
    w, wz = whole[1] - whole[0], zoomed[1] - zoomed[0]
    assert wz == pytest.approx(w / 2, rel=1e-6)
    assert (zoomed[0] + zoomed[1]) / 2 == pytest.approx(100.0) and (zoomed[2] + zoomed[3]) / 2 == pytest.approx(80.0)
    # following the swarm frames its agents, tighter than the whole run's box
    state = _dom(browser, des_page, "t=60&frame=follow")
    v, q = state["view"], np.array(state["positions"])
    assert v[1] - v[0] < w and (q[:, 0] >= v[0]).mean() >= 0.8 and (q[:, 0] <= v[1]).mean() >= 0.8
    # the wheel zooms about the pointer (the point under it stays put)
    chromium().evaluate("(() => { location.hash = 't=60'; const f = document.getElementById('field'), "
                     "r = f.getBoundingClientRect(); f.dispatchEvent(new WheelEvent('wheel', {clientX: r.left + 200, "
                     "clientY: r.top + 300, deltaY: -400, bubbles: true, cancelable: true})); return 1; })()")
    after = json.loads(chromium().evaluate("document.getElementById('state').textContent"))["view"]
    assert after[1] - after[0] < w * 0.7


def test_the_tooltip_says_what_the_isolation_test_said(runs, des_page, browser):
    out = browser(des_page, "t=40&hover=3")
    m = re.search(r'<div id="tip"[^>]*>(.*?)</div>', out, re.S)
    tip = _unescape(m.group(1))
    assert "its isolation test: " in tip and "\nlinked" not in tip


def test_a_page_keeps_fewer_frames_for_many_agents_and_refuses_past_two(tmp_path, monkeypatch):
    """The page's size follows agents x frames (about 23 bytes each): past MAX_AGENT_FRAMES
    fewer frames are kept and the summary says so; where not even 2 frames fit, one line."""
    import cosim
    import cosim.analysis.view as v
    from cosim.analysis.load import DamagedRun

    run = cosim.run(PAPER / "fig6.toml", out=tmp_path / "r", overrides={"time.duration_s": 100})
    monkeypatch.setattr(v, "MAX_AGENT_FRAMES", 7 * 30)
    d = v.view_data(run.path)
    assert len(d["frames"]) == 30 and d["meta"]["frames_limited_by_agents"]
    monkeypatch.setattr(v, "MAX_AGENT_FRAMES", 13)
    with pytest.raises(DamagedRun, match="too many to view"):
        v.view_data(run.path)


def test_markup_in_a_run_string_cannot_leave_the_data_block(tmp_path, chromium):
    """"<!--<script>" in a run.json string that reaches the page (here its engine's name) switched
    the HTML parser into a script's escaped state, and the page came up blank; the data block now
    holds no "<" or ">" at all, and the string reads back unchanged."""
    import cosim
    from cosim.analysis.view import render

    evil = "lockstep<!--<script></script><b>&amp;"
    run = cosim.run(PAPER / "fig6.toml", out=tmp_path / "r", overrides={"time.duration_s": 20})
    info = json.loads((run.path / "run.json").read_text())
    (run.path / "run.json").write_text(json.dumps({**info, "engine": evil}))
    page, _ = render(run.path)
    text = page.read_text()
    block = text.split('<script type="application/json" id="data">', 1)[1].split("</script>", 1)[0]
    assert "<" not in block and ">" not in block
    assert json.loads(block)["meta"]["engine"] == evil
    shown = chromium().show(page, "t=10", fresh=True)
    m = re.search(r'<pre id="state">(.*?)</pre>', shown, re.S)
    assert m and json.loads(_unescape(m.group(1)))["t"] == 10
