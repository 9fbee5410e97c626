"""Every number the README and docs/ quote from a campaign is read here from the committed result it
cites (issue 17): editing a number by hand, or regenerating a result without updating the text, fails.

Each :class:`Claim` is a place in a document (a regular expression whose groups are the quoted numbers)
and a function that computes the same text from the committed result (docs/results/*/results.json or
the report the same command wrote). The envelope table of the README is compared row by row with
docs/results/envelope/results.json (``rvhmpc experiment envelope --scenarios table3,...,delay120
--runs 40 --seed 1009 --workers 2``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


@cache
def envelope() -> dict:
    return json.loads((RESULTS / "envelope" / "results.json").read_text())["result"]


def _rows() -> dict[str, dict]:
    return {r["scenario"]: r for r in envelope()["rows"]}


def _report_value(path: str, pattern: str) -> str:
    m = re.search(pattern, (RESULTS / path).read_text())
    assert m, f"{path}: {pattern!r} not found"
    return m.group(1)


@dataclass(frozen=True)
class Claim:
    """Numbers quoted in ``doc`` (the groups of ``pattern``) and the same numbers from the result."""

    doc: str
    pattern: str
    expected: Callable[[], tuple[str, ...]]


def _totals() -> tuple[str, ...]:
    rows = envelope()["rows"]
    landed, runs = sum(r["landed"] for r in rows), sum(r["runs"] for r in rows)
    return str(landed), str(runs), f"{100 * landed / runs:.1f}", f"{envelope()['wall_time_s']:.0f}"


@cache
def camera() -> dict:
    return json.loads((RESULTS / "envelope-camera" / "results.json").read_text())["result"]


def _camera_claim() -> tuple[str, ...]:
    rows = {r["scenario"]: r for r in camera()["rows"]}
    landed = sum(r["landed"] for r in rows.values())
    runs = sum(r["runs"] for r in rows.values())
    return (
        str(landed),
        str(runs),
        f"{rows['camera']['position_error']['median']:.3f}",
        f"{rows['camera-stewart']['position_error']['median']:.3f}",
    )


@cache
def _bench() -> dict:
    return json.loads((RESULTS / "bench" / "bench.json").read_text())


def _bench_claim() -> tuple[str, ...]:
    """`rvhmpc bench --json docs/results/bench/bench.json`: the fast row's median / p99 and the DAQP
    loop's ratio, for all horizons and dN = 1."""
    rows = {(r["solver"], str(r["dN"])): r for r in _bench()["rows"]}
    out = []
    for dN in ("all", "1"):
        f = rows["fast", dN]
        out += [f"{f['median_ms']:.2f}", f"{f['p99_ms']:.2f}", f"{rows['daqp-loop', dN]['ratio']:.1f}"]
    return tuple(out)


@cache
def _first_run() -> dict:
    """`python benchmarks/first_run.py --json docs/results/bench/first_run.json`."""
    return json.loads((RESULTS / "bench" / "first_run.json").read_text())


def table4() -> dict:
    return json.loads((RESULTS / "table4" / "results.json").read_text())["result"]


def _t4_runs(method: str, group: str, dN: str) -> list[dict]:
    return [r for r in table4()["runs"] if (r["method"], r["group"], r["dN"]) == (method, group, dN)]


def _table4_claim() -> tuple[str, ...]:
    """The README's Table IV sentence: Pi 5 delays, dN = 1, each method."""
    paper, ours = _t4_runs("paper", "pi5", "1"), _t4_runs("rvhmpc", "pi5", "1")
    touch = [r["position_error"] for r in paper if r["position_error"] != "nan"]
    landed = [r["position_error"] for r in ours if r["success"]]
    return (
        str(sum(r["success"] for r in paper)),
        str(len(paper)),
        f"{sum(touch) / len(touch):.3f}",
        str(len(landed)),
        str(len(ours)),
        f"{sum(landed) / len(landed):.3f}",
    )


@cache
def ablation() -> dict[tuple[str, str], dict]:
    rows = json.loads((RESULTS / "ablation" / "results.json").read_text())["result"]["rows"]
    return {(r["variant"], r["scenario"]): r for r in rows}


def _ablation_claim() -> tuple[str, ...]:
    """The README's ablation sentences; "matters most" holds when no single departure's removal lands fewer
    gust runs than the tube offset's."""
    a = ablation()

    def frac(variant: str, scenario: str) -> tuple[str, str]:
        return str(a[(variant, scenario)]["landed"]), str(a[(variant, scenario)]["runs"])

    singles = [v for v, sc in a if sc == "gust" and v.startswith("no ")]
    most = min(a[(v, "gust")]["landed"] for v in singles) == a[("no tube-offset", "gust")]["landed"]
    runs = a[("rvhmpc", "gust")]["runs"]
    return (
        str(runs),
        f"{100 / runs:.0f}" if most else "not the largest effect",
        *frac("rvhmpc", "gust"),
        *frac("no tube-offset", "gust"),
        *frac("no disturbance-estimate", "gust"),
        *frac("no drag-feedforward", "gust"),
        *frac("no terminal-tilt", "gust"),
        *frac("paper", "gust"),
        *frac("paper", "wind"),
        *frac("paper", "table3"),
        *frac("paper", "stewart"),
    )


def _largest(field: str, fmt: str) -> str:
    return format(max(r[field]["max"] for r in envelope()["rows"] if r[field]["n"]), fmt)


@cache
def soak() -> dict:
    return json.loads((RESULTS / "soak" / "soak.json").read_text())


_WORDS = {1: "one", 2: "two", 3: "three", 4: "four"}


def _kill_claim() -> tuple[str, ...]:
    """The README's kill-table sentence: crashes at 1.0 s out of the heights (the same in both modes)."""
    d = json.loads((RESULTS / "bridge-kill" / "kill_table.json").read_text())
    crashes = {
        mode: sum(k["com_of_loss_t"] == 1.0 and k["outcome"].startswith("CRASH") for k in v["kills"])
        for mode, v in d["modes"].items()
    }
    assert len(set(crashes.values())) == 1, crashes
    return _WORDS[crashes["rates"]], _WORDS[len(d["heights_m"])]


def _conventions_claim() -> tuple[str, ...]:
    d = json.loads((RESULTS / "feasibility-conventions" / "results.json").read_text())
    best = min(d["rows"], key=lambda r: r["distance_m"])
    assert best["reading"] == "deck v_y sign" and best["v_max"] == 6.0, best
    return tuple(f"{v:.2f}" for v in (*best["x"], *best["y"]))


def _tilt_model(name: str) -> tuple[str, ...]:
    """Landed / runs of docs/results/tilt-model/NAME (an envelope campaign)."""
    res = json.loads((RESULTS / "tilt-model" / name / "results.json").read_text())["result"]
    rows = res["rows"]
    return str(sum(r["landed"] for r in rows)), str(sum(r["runs"] for r in rows))


CLAIMS = (
    Claim(
        "docs/results/tilt-model/README.md",
        r"\| hover \(default\) \| (\d+)/(\d+) \|",
        lambda: _tilt_model("hover"),
    ),
    Claim("docs/results/tilt-model/README.md", r"\| flat \| (\d+)/(\d+) \|", lambda: _tilt_model("flat")),
    Claim(
        "docs/results/README.md",
        r"m/s, gives x \[(-?[\d.]+), (-?[\d.]+)\] and y \[(-?[\d.]+), (-?[\d.]+)\] m\. No single reading",
        _conventions_claim,
    ),
    Claim(
        "README.md",
        r"setpoint fly into the deck at (\w+) of (\w+) heights",
        _kill_claim,
    ),
    Claim(
        "README.md",
        r"(\d+) steps \((\d+) warm-up\):\s+traced memory grew by ([\d.]+) MB after the warm-up",
        lambda: (str(soak()["steps"]), str(soak()["warmup"]), f"{soak()['memory_growth_mb']:.3f}"),
    ),
    Claim(
        "README.md",
        r"Step time: median ([\d.]+) ms on a machine at load ([\d.]+) on 2 cores",
        lambda: (f"{soak()['step_ms']['median']:.3f}", f"{soak()['load_average']:.1f}"),
    ),
    Claim(
        "README.md",
        r"\(`rvhmpc experiment ablation`, (\d+) runs per scenario on paired seeds: a screening, one run is "
        r"(\d+) %\)\.\s+In the gust, where ours landed (\d+)/(\d+), the tube-offset weight matters most "
        r"\((\d+)/(\d+) without it\), then the\s+disturbance estimate and the drag feed-forward "
        r"\((\d+)/(\d+) and (\d+)/(\d+) without\) and the terminal tilt weight \((\d+)/(\d+)\)\.\s+"
        r"The paper's controller, every departure off, lands (\d+)/(\d+) in the gust, (\d+)/(\d+) in the "
        r"wind, (\d+)/(\d+) on Table III\s+and (\d+)/(\d+) on the Stewart deck",
        _ablation_claim,
    ),
    Claim(
        "README.md",
        r"controller \(`--method paper`\) lands (\d+) of (\d+) runs: its touchdowns lie ([\d.]+) m from the "
        r"target on average,\s+beyond the 0.25 m tolerance \(the paper: 70.8 % and 0.16 m\)\. Ours lands "
        r"(\d+) of (\d+), ([\d.]+) m from it",
        _table4_claim,
    ),
    Claim("README.md", r"(\d+) of (\d+) landings \(([\d.]+) %\), (\d+) s on 2 cores", _totals),
    Claim(
        "README.md",
        r"none touched down faster than ([\d.]+) m/s along the normal",
        lambda: (_largest("normal_speed", ".2f"),),
    ),
    Claim(
        "README.md",
        r"the largest position error is ([\d.]+) m \(gust\)",
        lambda: (_largest("position_error", ".2f"),),
    ),
    Claim(
        "docs/parameters.md",
        r"lands (\d+)/(\d+) in the gust, with a median attitude error of ([\d.]+) deg on Table III, a\s+"
        r"median position error of ([\d.]+) m there, and a largest one of ([\d.]+) m \(gust\)",
        lambda: (
            str(_rows()["gust"]["landed"]),
            str(_rows()["gust"]["runs"]),
            f"{_rows()['table3']['attitude_error_deg']['median']:.1f}",
            f"{_rows()['table3']['position_error']['median']:.3f}",
            _largest("position_error", ".2f"),
        ),
    ),
    Claim(
        "README.md",
        r"landed\s+(\d+) of (\d+) runs, with a median position error of ([\d.]+) m "
        r"\(camera\) and ([\d.]+) m \(camera-stewart\)",
        _camera_claim,
    ),
    Claim(
        "README.md",
        r"searching\s+every\s+horizon\s+takes\s+([\d.]+)\s+ms\s+\(median\)\s+/\s+([\d.]+)\s+ms\s+\(p99\)\s+per\s+"
        r"step,\s+([\d.]+)x\s+faster\s+than\s+the\s+DAQP\s+loop;\s+dN\s+=\s+1\s+takes\s+([\d.]+)\s+/\s+([\d.]+)\s+ms,\s+"
        r"([\d.]+)x",
        _bench_claim,
    ),
    Claim(
        "README.md",
        r"compiles\s+the\s+kernels\s+once:\s+(\d+)\s+s\s+of\s+CPU\s+against\s+([\d.]+)\s+s\s+for\s+a\s+warm\s+landing",
        lambda: (f"{_first_run()['first']['cpu_s']:.0f}", f"{_first_run()['warm']['cpu_s']:.1f}"),
    ),
    Claim(
        "README.md",
        r"compiles\s+the\s+solver,\s+(\d+)\s+s\s+of\s+CPU\s+\(([\d.]+)\s+min\s+on\s+a\s+busy\s+2-core\s+VM\)",
        lambda: (f"{_first_run()['first']['cpu_s']:.0f}", f"{_first_run()['first']['wall_s'] / 60:.1f}"),
    ),
    Claim(
        "docs/results/README.md",
        r"The campaign is (\d+) RotorPy landings: (\d+) s on this 2-core machine",
        lambda: _totals()[1:4:2],
    ),
    Claim(
        "docs/results/README.md",
        r"the whole table, 6000 runs, in ([\d.]+) s on 2 cores",
        lambda: (_report_value("table2/report.md", r"Wall time: ([\d.]+) s"),),
    ),
    Claim(
        "docs/results/README.md",
        r"The whole table \(6000 runs\) took ([\d.]+) s in this run",
        lambda: (_report_value("table2/report.md", r"Wall time: ([\d.]+) s"),),
    ),
    Claim(
        "docs/results/README.md",
        r"stays reachable is ([\d.]+) \(closed form",
        lambda: (_report_value("table2/report.md", r"the deck tilt fits X - E: (\d+\.\d+)"),),
    ),
)


# ------------------------------------------------------------------ docs/results/realistic-vehicle.md
REALISTIC_DOC = "docs/results/realistic-vehicle.md"
REALISTIC_SCENARIOS = ("mismatch", "estimate", "sea", "combined", "payload", "weak")


@cache
def realistic() -> dict:
    return json.loads((RESULTS / "envelope-realistic" / "results.json").read_text())["result"]


def _words(pattern: str) -> str:
    """``pattern`` with each space matching any run of white space (the document's line breaks)."""
    return pattern.replace(" ", r"\s+")


def _realistic_row(name: str) -> Callable[[], tuple[str, ...]]:
    def expected() -> tuple[str, ...]:
        r = {x["scenario"]: x for x in realistic()["rows"]}[name]
        g, pos, att = r["guarantee"], r["position_error"], r["attitude_error_deg"]
        b = g["bound"]
        return (
            str(r["landed"]),
            str(r["runs"]),
            f"{pos['median']:.3f}",
            f"{pos['max']:.3f}",
            f"{r['tangential_speed']['max']:.2f}",
            f"{att['median']:.1f}",
            f"{att['max']:.1f}",
            f"{100 * g['in_w'][3]:.1f}",
            f"{100 * g['in_e']:.1f}",
            f"{b[0]:.3f}",
            f"{b[1]:.3f}",
            f"{b[3]:.2f}",
        )

    return expected


def _realistic_total() -> tuple[str, ...]:
    rows = realistic()["rows"]
    return str(sum(r["landed"] for r in rows)), str(sum(r["runs"] for r in rows))


def _prediction(deck: str, comp: str) -> tuple[str, ...]:
    m = re.search(
        rf"\| {re.escape(deck)} \| {re.escape(comp)} \| ([\d.]+) \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+) "
        r"\| [\d.]+ \| ([\d.]+) %",
        (RESULTS / "prediction-error" / "report.md").read_text(),
    )
    assert m, f"prediction-error/report.md: no row {deck} {comp}"
    return m.groups()


def _terms(term: str) -> tuple[str, ...]:
    m = re.search(
        rf"\| {re.escape(term)} \| ([\d.]+) \| ([\d.]+) \| ([\d.-]+) \| ([\d.-]+) \|",
        (RESULTS / "tube-from-data" / "residual_terms.md").read_text(),
    )
    assert m, f"tube-from-data/residual_terms.md: no row {term!r}"
    return m.groups()


REALISTIC = (
    *(
        Claim(
            REALISTIC_DOC,
            rf"\| `{name}` \| (\d+)/(\d+) \| ([\d.]+) / ([\d.]+) \| ([\d.]+) \| ([\d.]+) / ([\d.]+) "
            r"\| ([\d.]+) % \| ([\d.]+) % \| ([\d.]+) / ([\d.]+) / ([\d.]+) \|",
            _realistic_row(name),
        )
        for name in REALISTIC_SCENARIOS
    ),
    Claim(REALISTIC_DOC, r"In all: (\d+)/(\d+) landed", _realistic_total),
    Claim(
        REALISTIC_DOC,
        _words(
            r"position reference is ([\d.]+) m one step ahead and ([\d.]+) m at j = 30 \(held out on "
            r"other seeds: ([\d.]+) %"
        ),  # fmt: skip
        lambda: _prediction("table3 (table_iii)", "p_x m"),
    ),
    Claim(
        REALISTIC_DOC,
        _words(r"vertical reference's bound reaches ([\d.]+) m \(held out ([\d.]+) %\)"),
        lambda: _prediction("sea (sea_state)", "p_z m")[1:],
    ),
    Claim(
        REALISTIC_DOC,
        _words(r"\(`residual_terms.md`, ([\d.]+) m/s\^2 on v and ([\d.]+) rad/s on theta"),
        lambda: _terms("residual (eq. 11)")[:2],
    ),
    Claim(
        REALISTIC_DOC,
        _words(r"the theta rate falls to ([\d.]+) rad/s without it"),
        lambda: _terms("rate loop")[3:],
    ),
    Claim(
        REALISTIC_DOC,
        _words(r"v falls to ([\d.]+) m/s\^2 without it"),
        lambda: _terms("vertical thrust")[2:3],
    ),
    Claim(REALISTIC_DOC, _words(r"thrust map, is ([\d.]+) m/s\^2"), lambda: _terms("remainder")[:1]),
)
CLAIMS = CLAIMS + REALISTIC


def mismatches(claim: Claim, text: str) -> list[str]:
    """What is wrong with ``claim`` in the document ``text`` (empty when every quote is right)."""
    found = re.findall(claim.pattern, text)
    if not found:
        return [f"{claim.doc}: the sentence {claim.pattern!r} is gone; update the claim with the text"]
    expected = claim.expected()
    out = []
    for got in found:
        got = (got,) if isinstance(got, str) else tuple(got)
        if got != expected:
            out.append(f"{claim.doc}: quotes {got}, the committed result gives {expected}")
    return out


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: f"{c.doc}:{c.pattern[:40]}")
def test_quoted_numbers_come_from_the_committed_result(claim):
    assert mismatches(claim, (ROOT / claim.doc).read_text()) == []


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: f"{c.doc}:{c.pattern[:40]}")
def test_a_number_edited_by_hand_fails(claim):
    """Each quote, its first number changed by hand in the document: the check reports it."""
    text = (ROOT / claim.doc).read_text()
    m = re.search(claim.pattern, text)
    old = m.group(1)
    if old in _WORDS.values():  # a number in words
        new = next(w for w in _WORDS.values() if w != old)
    elif old.isdigit():
        new = str(int(old) + 1)
    else:
        new = f"{float(old) + 0.1:.{len(old.split('.')[1])}f}"
    edited = text[: m.start(1)] + new + text[m.end(1) :]
    assert mismatches(claim, edited)


def _readme_envelope_table() -> list[list[str]]:
    text = (ROOT / "README.md").read_text()
    start = text.index("| scenario | landed | issue 9 target |")
    lines = []
    for line in text[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        lines.append([c.strip() for c in line.strip("|").split("|")])
    return lines


def test_readme_envelope_table_is_the_committed_campaign():
    """Row by row, in the order of the campaign: landed/runs, the target verdict, the median position and
    attitude errors, the mean landing time, the failure causes counted."""
    rows = envelope()["rows"]
    table = _readme_envelope_table()
    assert len(table) == len(rows)
    for cells, r in zip(table, rows):
        landed, target, pos, att, t_land, failures = cells[1:7]
        assert landed == f"{r['landed']}/{r['runs']}", r["scenario"]
        if r["target"] in (None, "nan"):  # no target: stored as nan
            assert target == "--", r["scenario"]
        else:
            need = round(r["target"] * r["runs"])
            verdict = "met" if r["landed"] >= need else "missed"
            assert target == f"{need}/{r['runs']} {verdict}", r["scenario"]
        assert pos == f"{r['position_error']['median']:.3f}", r["scenario"]
        assert att == f"{r['attitude_error_deg']['median']:.1f}", r["scenario"]
        assert t_land == f"{r['landing_time']['mean']:.2f}", r["scenario"]
        failed = r["runs"] - r["landed"]
        assert (failures == "") == (failed == 0), r["scenario"]
        if failed:
            assert failures.startswith(f"{failed} "), r["scenario"]


def _fmt_range(row: dict) -> str:
    def f(v) -> str:
        return "nan" if v == "nan" else f"{v:.3f}"

    return f"[{f(row['lo'])}, {f(row['hi'])}]"


def test_velocity_bound_table_is_the_committed_sweep():
    """docs/results/feasibility/velocity-bound.md, row by row, against each bound's results.json."""
    base = RESULTS / "feasibility"
    text = (base / "velocity-bound.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("| ") and "velocity bound" not in line]
    dirs = {"3": base / "velocity-bound/v3", "4": base, "6": base / "velocity-bound/v6"}
    dirs["10"] = base / "velocity-bound/v10"
    assert len(table) == len(dirs)
    for line in table:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows = json.loads((dirs[cells[0]] / "results.json").read_text())["result"]["rows"]
        by = {(r["case"], r["variant"], r["axis"]): r for r in rows}
        assert cells[2] == _fmt_range(by[("hover, flat deck", "ours", "x")]), cells[0]
        assert cells[3] == _fmt_range(by[("moving", "ours", "x")]), cells[0]
        assert cells[4] == _fmt_range(by[("moving", "ours", "y")]), cells[0]
        assert (cells[5] == "-") == (by[("moving", "ours", "x")]["infeasible_axes"] == ""), cells[0]
    v3 = {
        (r["case"], r["axis"]): r
        for r in json.loads((dirs["3"] / "results.json").read_text())["result"]["rows"]
    }
    v6 = {
        (r["case"], r["axis"]): r
        for r in json.loads((dirs["6"] / "results.json").read_text())["result"]["rows"]
    }
    quoted = [f"±{v3[('hover, flat deck', 'x')]['hi']:.2f}"]  # the prose rounds the table
    quoted += [f"[{v6[('moving', a)]['lo']:.2f}, {v6[('moving', a)]['hi']:.2f}]" for a in ("x", "y")]
    for q in quoted:
        assert q in text, q
