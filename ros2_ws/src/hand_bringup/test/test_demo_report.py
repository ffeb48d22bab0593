"""The demo's table judges a hold only over a whole window: a phase cut short by its
wall-time limit says "cut", not "no" (a loaded machine made the demo report a hold it had
not finished watching as failed)."""

from __future__ import annotations

from pathlib import Path

from hand_bringup.demo_analysis import PhaseReport
from hand_bringup.demo_report import missing, table
from hand_sim.grasp_evaluation import GraspResult

FORCES = {"thumb": 1.0, "index": 1.0, "middle": 1.0}


def _row(covered: float, moved: float) -> tuple[str, list[str]]:
    result = GraspResult(first_contact=5.0, covered=covered, moved=moved, tip_forces=FORCES,
                         window=2.0, touching=list(FORCES), since="release")
    report = PhaseReport("precision", "sphere", Path("bag"), grasp_result=result)
    return table([report])[-1].split()[-2], missing([report])


def test_a_whole_window_is_judged_and_a_cut_one_is_not():
    assert _row(2.0, 0.003)[0] == "YES"
    assert _row(2.0, 0.010)[0] == "no"  # moved 10 mm over the whole window: dropped
    held, notes = _row(1.1, 0.003)
    assert held == "cut" and any("not judged" in n and "1.1 s" in n for n in notes), notes
    assert _row(1.1, 0.010)[0] == "no"  # 10 mm within the part watched: already dropped
