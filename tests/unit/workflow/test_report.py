"""report.md embeds figures in every format `--format` can write."""

import json

from goalbayes.workflow.report import build_report


def test_report_embeds_svg_and_links_pdf(tmp_path):
    run = tmp_path / "toy"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"value": 1.5}))
    (run / "config.json").write_text(json.dumps({"seed": 10000}))
    for name in ("curve.svg", "map.pdf", "bars.png"):
        (run / name).write_text("x")
    text = build_report(tmp_path, ["toy"])
    assert "![toy: curve.svg](toy/curve.svg)" in text
    assert "![toy: bars.png](toy/bars.png)" in text
    assert "[toy: map.pdf](toy/map.pdf)" in text
    assert "![toy: map.pdf]" not in text
