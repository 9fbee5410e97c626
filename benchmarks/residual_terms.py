"""What makes the x-axis residual of eq. (11) large on the RotorPy X500: a per-term decomposition.

For consecutive landing steps k, k+1 the discrete residual w_k = x_{k+1} - A x_k - B u_k of the x axis
(p_x, v_x, theta) is split exactly into terms computed from the step records (the state the step saw,
the input held, the disturbance estimate), with the controller's tilt state in the hover sense
(``control.tilt_model = "hover"``, the default) theta_k = beta_k - c v_k / g + d_k / g, beta = b3_x / b3_z,
c = ``control.drag_rate``, d = the disturbance estimate:

rate loop
    theta: (beta_{k+1} - beta_k) - dt u_k, the tilt the vehicle reached against the commanded rate held
    over the period; its effect on v and p by the trapezoid (g dt / 2, g dt^2 / 6 times it).
vertical thrust
    v: dt a_z beta-bar, the held vertical acceleration a_z tilted by the mean beta (the hover sense leaves
    (g + a_z) b3_x / b3_z - g b3_x / b3_z to W).
drag in the state
    theta: -c (v_{k+1} - v_k) / g, the known drag folded into the tilt state moving with the velocity.
estimate update
    theta: (d_{k+1} - d_k) / g, the disturbance estimate's step folded into the tilt state.
remainder
    everything else (the unknown acceleration minus the estimate: wind, drag mismatch, thrust map, the
    nonlinearity within the period); the terms sum to w_k exactly.

The axis states are absolute (vehicle position and velocity in the world frame; the deck enters only the
reference), so the deck's motion is not a term of the residual. Each term is mapped to rates with the
ZOH G^{-1} (the units of ``axes.x.w_max``); the table gives per rate component the 99 % quantile of the
term alone and of the residual with the term removed.

    PYTHONPATH=src python benchmarks/residual_terms.py --out docs/results/tube-from-data
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.constants import GRAVITY
from rvhmpc.experiments.envelope import SCENARIOS, scenario_config
from rvhmpc.experiments.landing import run_landing
from rvhmpc.models import axis_model, disturbance_map
from rvhmpc.tube import cached_tubes
from rvhmpc.types import VehicleState

log = logging.getLogger("residual_terms")
TERMS = ("rate loop", "vertical thrust", "drag in the state", "estimate update")


def _terms(res, cfg) -> dict[str, np.ndarray]:
    """Per term (and "residual", "remainder"), (k, 3) discrete x-axis residual parts of a landing."""
    dt, g, c = cfg.mpc.dt, GRAVITY, cfg.control.drag_rate
    d = axis_model("x").discretize(dt)
    recs = res.records
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("residual", *TERMS, "remainder", "identity")}
    for r0, r1 in zip(recs[:-1], recs[1:]):
        if r0.phase != "landing" or not np.isclose(r1.t - r0.t, dt, atol=1e-6):
            continue
        b0, b1 = (VehicleState.from_euler(r.t, r.position, r.velocity, r.euler, r.body_rates).rotation[:, 2]
                  for r in (r0, r1))  # fmt: skip
        beta0, beta1 = b0[0] / b0[2], b1[0] / b1[2]
        x0, x1, u = np.asarray(r0.x["x"]), np.asarray(r1.x["x"]), float(r0.u[0])
        w = x1 - d.A @ x0 - d.B[:, 0] * u
        lag = beta1 - beta0 - dt * u
        parts = {
            "rate loop": np.array([g * dt**2 / 6 * lag, g * dt / 2 * lag, lag]),
            "vertical thrust": np.array([0.0, dt * float(r0.u[2]) * (beta0 + beta1) / 2, 0.0]),
            "drag in the state": np.array([0.0, 0.0, -c * (x1[1] - x0[1]) / g]),
            "estimate update": np.array([0.0, 0.0, (r1.d_hat[0] - r0.d_hat[0]) / g]),
        }
        out["residual"].append(w)
        for k, v in parts.items():
            out[k].append(v)
        out["remainder"].append(w - sum(parts.values()))
        # the tilt state's definition (hover sense): theta = beta - c v / g + d / g
        out["identity"].append(np.array([x0[2] - (beta0 - c * x0[1] / g + r0.d_hat[0] / g)]))
    return {k: np.asarray(v) for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/residual-terms")
    p.add_argument("--scenarios", default="table3,wind")
    p.add_argument("--seeds", default="31,32")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    base = load_config()
    tubes = cached_tubes(base)
    G = disturbance_map(axis_model("x").A, base.mpc.dt, "zoh")
    pooled: dict[str, list[np.ndarray]] = {}
    check = []
    for name in args.scenarios.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            cfg, start = scenario_config(base, SCENARIOS[name], seed)
            res = run_landing(cfg, tubes, initial_offset=start)
            log.info("%s seed %d: %s, %d steps", name, seed, res.outcome.value, len(res.steps))
            parts = _terms(res, cfg)
            check.append(float(np.max(np.abs(parts.pop("identity")))))
            for k, v in parts.items():
                pooled.setdefault(k, []).append(v)
    rates = {k: np.linalg.solve(G, np.vstack(v).T).T for k, v in pooled.items()}
    base_r = rates["residual"]
    q = lambda a: np.quantile(np.abs(a), 0.99, axis=0)  # noqa: E731
    rows = [f"| residual (eq. 11) | {q(base_r)[1]:.3f} | {q(base_r)[2]:.3f} | - | - |"]
    for k in (*TERMS, "remainder"):
        alone, without = q(rates[k]), q(base_r - rates[k])
        rows.append(f"| {k} | {alone[1]:.3f} | {alone[2]:.3f} | {without[1]:.3f} | {without[2]:.3f} |")
    known = sum(rates[k] for k in TERMS)
    rows.append(
        f"| all four named terms | {q(known)[1]:.3f} | {q(known)[2]:.3f} | {q(base_r - known)[1]:.3f} | "
        f"{q(base_r - known)[2]:.3f} |"
    )
    cmd = (
        f"PYTHONPATH=src python benchmarks/residual_terms.py --out {args.out} "
        f"--scenarios {args.scenarios} --seeds {args.seeds}"
    )
    text = [
        "# The x-axis residual of eq. (11), term by term",
        "",
        f"Regenerate: `{cmd}`.",
        "",
        f"{len(base_r)} landing steps of {len(check)} RotorPy landings (envelope scenarios {args.scenarios}, "
        f"seeds {args.seeds}, default configuration, thrust estimate off). Each step's x-axis residual "
        "w_k = x_{k+1} - A x_k - B u_k is split exactly into the terms below "
        "(`benchmarks/residual_terms.py`, module docstring; the recorded tilt states match their "
        f"definition theta = beta - c v / g + d / g to {max(check):.1e}); each term is mapped to rates "
        "with the ZOH G^-1 (the units of `axes.x.w_max`: v in m/s^2, theta in rad/s). Columns: the 99 % "
        "quantile of |term| alone, and of the residual with the term removed.",
        "",
        "| term | alone: v m/s^2 | alone: theta rad/s | residual without it: v m/s^2 "
        "| without it: theta rad/s |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "The axis states are absolute (world-frame position and velocity; the deck enters only the "
        "reference), so the deck's motion is not a term of the residual.",
        "",
    ]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "residual_terms.md").write_text("\n".join(text))
    log.info("wrote %s", out / "residual_terms.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
