"""report.html (cosim.output.report_page): written by ``cosim run`` for any system, self-contained (it opens
offline and requests nothing), its plot rendered in headless Chromium, its traces the recorded rows
(every peak kept where the page reduces a long series)."""
import re

import numpy as np
import pytest

from browser import figure_of, render, render_with_screenshot, values_of
from cfmu_build import chain_system
from cosim import read_timeseries
from cosim.cli import main
from cosim.output.report_page import MAX_POINTS, reduced_indices


@pytest.fixture(scope="module")
def oscillator_run(c_fmus, tmp_path_factory):
    """``cosim run`` of the lone oscillator FMU (x0 = 1 m, 10 s at 1 ms: 10,001 rows, more than the
    page shows of one trace)."""
    out = tmp_path_factory.mktemp("report") / "run"
    rc = main(["run", str(c_fmus["oscillator"]), "--param", "oscillator.x0=1", "--step-size", "0.001",
               "--output", str(out), "--quiet", "--no-progress"])
    assert rc == 0
    return out


def test_reduced_indices_keep_every_block_extreme():
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(size=10_001))
    y[1234], y[8765], y[40] = 1e3, -1e3, np.nan              # a spike, a dip and a gap
    idx = reduced_indices(y, 2000)
    assert len(idx) <= 2002 and np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == len(y) - 1
    assert {1234, 8765} <= set(idx)
    size = -(-len(y) // 1000)
    for start in range(0, len(y), size):                    # each block's min and max are shown
        block = y[start:start + size]
        assert start + np.nanargmax(block) in idx and start + np.nanargmin(block) in idx
    assert np.array_equal(reduced_indices(y[:500], 2000), np.arange(500))


def test_cosim_run_page_is_self_contained_and_shows_the_recorded_rows(oscillator_run):
    page = (oscillator_run / "report.html").read_text()
    assert len(page) < 8e6
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)\s*=", page, re.I)   # nothing loaded from outside
    assert "<script>/**\n* plotly.js v" in page                              # plotly.js inline
    fig = figure_of(page)
    table = read_timeseries(oscillator_run)
    names = [t["name"] for t in fig["data"]]
    assert names == ["oscillator.x [m]", "oscillator.v [m/s]"]
    assert [t["visible"] for t in fig["data"]] == [True, "legendonly"]      # the first variable shown
    for trace, column in zip(fig["data"], ("oscillator.x", "oscillator.v")):
        x, y = values_of(trace["x"]), values_of(trace["y"])
        assert len(x) <= MAX_POINTS + 2 < len(table)                          # reduced for the page ...
        rows = np.searchsorted(table.time, x)
        assert np.array_equal(table.time[rows], x)                            # ... to recorded rows
        assert np.allclose(y, table[column][rows], rtol=1e-6, atol=1e-7 * np.ptp(table[column]))
        assert y.max() == np.float32(table[column].max()) and y.min() == np.float32(table[column].min())
    assert f"at most {MAX_POINTS} of its 10001 rows" in page                 # and the page says so
    assert "<td>base_step</td><td>0.001</td><td>command line</td>" in page    # settings with their origins
    assert re.search(r"<td>stop_time</td><td>10</td><td>[^<-]+</td>", page)


def test_the_page_renders_in_chromium_offline(oscillator_run, tmp_path):
    page = oscillator_run / "report.html"
    dom, requests, png = render_with_screenshot(page, tmp_path / "chromium", tmp_path / "report.png")
    assert requests == []                                    # the page asked for nothing over the network
    assert 'class="main-svg"' in dom                         # plotly.js ran and drew its SVG
    lines = re.findall(r'class="js-line"[^>]* d="(M[^"]+)"', dom)
    drawn = max(lines, key=len)                              # the trace shown (legend entries: one segment each)
    xy = np.array([[float(v) for v in p.split(",")] for p in re.split("[ML]", drawn)[1:]])
    assert np.ptp(xy[:, 0]) > 800                            # across the plot's width: all 10 s
    dy = np.sign(np.diff(xy[:, 1]))
    dy = dy[dy != 0]
    assert np.count_nonzero(np.diff(dy)) == 4                # the turning points of x = cos(sqrt(2) t) in 10 s
    assert "value [m]" in dom                                # the y axis names the unit of what is shown
    assert "oscillator.v [m/s]" in dom                       # the other variable is in the legend to pick
    print(f"\nscreenshot of report.html: {png}")
    from matplotlib.image import imread
    pixels = imread(png)[..., :3]
    trace_blue = np.all(np.abs(pixels - np.array([0x63, 0x6E, 0xFA]) / 255) < 0.08, axis=-1)
    assert trace_blue.sum() > 500                            # the trace's colour is on the screenshot


def test_a_page_without_its_plotly_js_is_caught(oscillator_run, tmp_path):
    """The checks above fail for a page that needs the network: plotly.js from a CDN instead of inline."""
    page = (oscillator_run / "report.html").read_text()
    start = page.index('<script>/**\n* plotly.js')
    end = page.index("</script>", start) + len("</script>")
    cdn = tmp_path / "cdn.html"
    cdn.write_text(page[:start] + '<script src="https://cdn.plot.ly/plotly-3.0.0.min.js"></script>' + page[end:])
    dom, requests = render(cdn, tmp_path / "chromium")
    assert requests == ["https://cdn.plot.ly/plotly-3.0.0.min.js"]
    assert 'class="main-svg"' not in dom


def test_a_failed_run_gets_its_page(c_fmus, tmp_path):
    chain_system(c_fmus).write_ssd(tmp_path / "chain")
    rc = main(["run", str(tmp_path / "chain"), "--param", "G.fault_mode=2", "--param", "G.fault_time=0.01",
               "--output", str(tmp_path / "res"), "--quiet", "--no-progress"])
    assert rc == 1
    page = (tmp_path / "res" / "report.html").read_text()
    assert "chain: failed" in page and "fmi2DoStep returned fmi2Fatal at t = 0.01 s" in page
    fig = figure_of(page)
    assert values_of(fig["data"][0]["x"])[-1] == pytest.approx(0.01)      # the rows up to the failure
    assert main(["run", str(tmp_path / "chain"), "--output", str(tmp_path / "res2"), "--quiet", "--no-progress",
                 "--no-report"]) == 0
    assert not (tmp_path / "res2" / "report.html").exists()
