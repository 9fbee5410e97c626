"""How docs/results/table4 was assembled from two campaigns.

    python docs/results/table4/merge.py PAPER_DIR RVHMPC_DIR OUT

PAPER_DIR: the --out of ``rvhmpc experiment table4 --method paper --workers 1``; RVHMPC_DIR: a directory
holding the results.json of docs/results/table4 at commit 0d1d304. ``rvhmpc experiment table4`` runs both
methods in one campaign instead.
"""

import sys

from rvhmpc.experiments.paper.table4 import merge_table4
from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report

_, paper = load_experiment_result(sys.argv[1])
_, ours = load_experiment_result(sys.argv[2])
load = paper.versions.get("load average (1 min)", "?")
notes = (
    "**How this result was made.** Two campaigns of the same settings and seed, joined by "
    "`rvhmpc.experiments.paper.table4.merge_table4` (docs/results/table4/merge.py): the `paper` rows are "
    "`rvhmpc experiment table4 --method paper --workers 1` run with this code "
    f"({paper.wall_time_s:.0f} s on one worker of the shared 2-core machine, load {load}); the `rvhmpc` "
    "rows are the campaign committed before the methods existed (commit 0d1d304, `rvhmpc experiment "
    f"table4`, {ours.wall_time_s:.0f} s on 2 workers), not re-run with this code for lack of CPU on the "
    "shared machine (its configuration is completed below). `rvhmpc experiment table4 --workers 1 --out "
    "docs/results/table4` runs both methods with this code. Evidence that this code lands as the code of "
    "that campaign did: the `rvhmpc` variant of docs/results/ablation, run with this code, repeats the 40 "
    "runs it shares with the envelope campaign committed before 0d1d304 (62c3bc6) with the same outcomes "
    "and touchdown position errors within 4e-16 m.",
)
write_experiment_report("table4", merge_table4([paper, ours], notes), sys.argv[3])
