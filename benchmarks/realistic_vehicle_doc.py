"""Writes docs/results/realistic-vehicle.md from the committed results (numbers checked by tests/test_numbers.py)."""
import json, re
from pathlib import Path
R = Path("docs/results")
env = json.loads((R / "envelope-realistic/results.json").read_text())["result"]
rows = env["rows"]
tol = env["touchdown"]
def pct(v): return f"{100*v:.1f} %"
lines = []
for r in rows:
    g = r["guarantee"]; b = g["bound"]
    lines.append(
        f"| `{r['scenario']}` | {r['landed']}/{r['runs']} | {r['position_error']['median']:.3f} / {r['position_error']['max']:.3f} "
        f"| {r['tangential_speed']['max']:.2f} | {r['attitude_error_deg']['median']:.1f} / {r['attitude_error_deg']['max']:.1f} "
        f"| {pct(g['in_w'][3])} | {pct(g['in_e'])} | {b[0]:.3f} / {b[1]:.3f} / {b[3]:.2f} |")
landed = sum(r["landed"] for r in rows); runs = sum(r["runs"] for r in rows)
pe = (R / "prediction-error/report.md").read_text()
def pe_row(deck, comp):
    m = re.search(rf"\| {re.escape(deck)} \| {re.escape(comp)} \| ([\d.]+) \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) %", pe)
    return m.groups()
rt = (R / "tube-from-data/residual_terms.md").read_text()
def rt_row(term):
    m = re.search(rf"\| {re.escape(term)} \| ([\d.]+) \| ([\d.]+) \| ([\d.-]+) \| ([\d.-]+) \|", rt)
    return m.groups()
t3 = pe_row("table3 (table_iii)", "p_x m"); sea = pe_row("sea (sea_state)", "p_z m")
base = rt_row("residual (eq. 11)"); lag = rt_row("rate loop"); vt = rt_row("vertical thrust"); rem = rt_row("remainder")
counts = sorted({r["runs"] for r in rows}, reverse=True)
text = f"""# The realistic vehicle: the thrust-gain estimate over 40-run campaigns, and what the guarantee covers (issue 22)

All numbers below come from committed results: the campaign in
[`envelope-realistic/`](envelope-realistic/report.md) (its command in `envelope-realistic/command.txt`,
the thrust estimate switched on by [`thrust-estimate.toml`](envelope-realistic/thrust-estimate.toml):
`[control] thrust_estimate = true`, off by default), the deck-prediction bound in
[`prediction-error/`](prediction-error/report.md) and the residual decomposition in
[`tube-from-data/residual_terms.md`](tube-from-data/residual_terms.md). The campaign's seed (4242) is not
one the W data or the tests used; run i of every scenario has the same seed, deck phase and start.
(The 3-run samples of the first look, estimator off against on, were not committed and are not quoted
any more.)

## The six scenarios with the thrust estimate on

Position error and attitude error: median / max over the runs [m], [deg]; tangential speed: max [m/s].
Guarantee columns (`rvhmpc.mission.guarantee`, per scenario over every run's landing steps): the share
of residual vectors of eq. (11) inside the flown tube's W on all axes at once, the share of steps with
x - z_0 in E, and the certified touchdown bound (E's projection plus the deck EKF's 99 % prediction
error bound, largest over the runs): position [m] / tangential speed [m/s] / attitude [deg], against the
tolerances {tol['position']:g} m / {tol['tangential_speed']:g} m/s / {tol['attitude_deg']:g} deg.

| scenario | landed | position error | tangential speed | attitude error | residuals in W | x - z_0 in E | certified bound |
|---|---|---|---|---|---|---|---|
""" + "\n".join(lines) + f"""

In all: {landed}/{runs} landed, none outside a tolerance (the campaign was run one scenario at a time and
merged, `benchmarks/merge_envelope.py`: the same runs as one campaign, since run i's seed does not depend
on the scenarios selected).

## What the guarantee covers, and what it does not

- **W does not hold the residuals.** The tube flown is the release's (the paper's W: zero position and
  velocity components), so no residual vector of the RotorPy vehicle is inside it (column "residuals in
  W"): Proposition 1 is not in force on any landing step, and every landing's verdict is "does not hold:
  W covers 0.0 % of residual vectors". The landings succeed because the controller re-plans every step,
  not because of the tube. x - z_0 in E holds at every step because the MPC imposes it, which is not
  the guarantee.
- **The certified bound exceeds the tolerances** in position and tangential speed in every scenario
  (and in attitude on the sea-state deck): E's projection alone is beyond them (the issue's +-0.42 m per
  axis), and the prediction bound adds to it.
- **The deck prediction error is now in the bound.** On the Table III deck the 99 % bound of the x
  position reference is {t3[0]} m one step ahead and {t3[1]} m at j = 30 (held out on other seeds: {t3[3]} %
  of predictions inside); on the sea-state deck the vertical reference's bound reaches {sea[1]} m
  (held out {sea[3]} %) at j = 30: the
  plan's arrival point is that uncertain 1.5 s ahead, and on that deck the bound exceeds the attitude
  tolerance too.
- **What makes the x residual large** (`residual_terms.md`, {base[0]} m/s^2 on v and {base[1]} rad/s on theta
  at the 99 % quantile): the rate loop's lag behind the commanded tilt rate is the theta part (the theta
  rate falls to {lag[3]} rad/s without it), and the held vertical acceleration tilted by the attitude,
  a_z b3_x / b3_z, which the hover-sense tilt state leaves to W, is most of the v part (v falls to
  {vt[2]} m/s^2 without it; the remainder, wind, drag mismatch and the thrust map, is {rem[0]} m/s^2). The
  axis model must add the rate loop (as a state, or its exact compensation) and the thrust's vertical
  part in the tilt state before a W from data can be small enough to carry a tube.
"""
Path("docs/results/realistic-vehicle.md").write_text(text)
