"""Flight log: strict JSON lines, NaN kept, round trip, a log cut short by a kill is still readable."""

from __future__ import annotations

import enum
import json
import math

import numpy as np
import pytest

from rvhmpc.bridge.flightlog import FORMAT, FlightLogWriter, read_flight_log


class _Colour(enum.Enum):
    RED = "red"


def test_round_trip_with_numpy_enums_and_non_finite(tmp_path):
    path = tmp_path / "sub" / "f.jsonl"
    with FlightLogWriter(path, {"url": "udpout:127.0.0.1:14580", "bound": [1.0, math.inf]}) as w:
        w.step(
            {"k": 0, "t": 0.05, "pilot": {"x": np.array([1.0, np.nan]), "n": np.int64(3)}, "c": _Colour.RED}
        )
        w.step({"k": 1, "t": 0.10, "pilot": None})
        w.event(0.1, "abort", "deck pose is NaN", reason="non-finite", value=float("nan"))
        w.summary({"outcome": "aborted", "exit_code": 1})
    for line in path.read_text().splitlines():
        json.loads(line, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    log = read_flight_log(path)
    assert log.header["format"] == FORMAT and log.header["version"] == 1
    assert log.header["bound"] == [1.0, math.inf]
    assert [s["k"] for s in log.steps] == [0, 1]
    x = log.steps[0]["pilot"]["x"]
    assert x[0] == 1.0 and math.isnan(x[1]) and log.steps[0]["c"] == "red"
    assert log.pilot_records() == [log.steps[0]["pilot"]]
    ev = log.events_of("abort")[0]
    assert ev["data"]["reason"] == "non-finite" and math.isnan(ev["data"]["value"])
    assert log.summary == {"outcome": "aborted", "exit_code": 1} and not log.truncated


def test_a_log_cut_mid_line_reads_up_to_its_last_complete_line(tmp_path):
    path = tmp_path / "f.jsonl"
    w = FlightLogWriter(path, {})
    w.step({"k": 0})
    w.step({"k": 1})
    w.close()
    text = path.read_text()
    path.write_text(text + '{"type":"step","k":2,"pil')  # the process died while writing
    log = read_flight_log(path)
    assert [s["k"] for s in log.steps] == [0, 1] and log.truncated and log.summary is None


def test_not_a_flight_log_is_refused(tmp_path):
    p = tmp_path / "x.jsonl"
    p.write_text('{"type":"header","format":"something-else"}\n')
    with pytest.raises(ValueError, match="not an rvhmpc flight log"):
        read_flight_log(p)
    p.write_text(json.dumps({"type": "header", "format": FORMAT, "version": 99}) + "\n")
    with pytest.raises(ValueError, match="newer"):
        read_flight_log(p)
    p.write_text(json.dumps({"type": "header", "format": FORMAT, "version": 1}) + "\n{oops\n{}\n")
    with pytest.raises(ValueError, match="line 2"):
        read_flight_log(p)


def test_in_memory_writer_and_unwritable_values():
    w = FlightLogWriter(None, {"a": 1})
    w.step({"k": 0})
    assert [line["type"] for line in w.lines] == ["header", "step"]
    with pytest.raises(TypeError, match="cannot write a object"):
        w.step({"bad": object()})
