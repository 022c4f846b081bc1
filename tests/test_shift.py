"""The distribution-shift report: TTT on task frames lowers the held-out task reconstruction loss."""

from ttt_mc.training import shift


def test_ttt_lowers_the_heldout_task_loss_and_writes_grids(tmp_path):
    losses = shift.main(
        [
            "--image-size",
            "32",
            "--frames",
            "64",
            "--rounds",
            "3",
            "--steps",
            "4",
            "--optimizer",
            "adam",
            "--out",
            str(tmp_path),
        ]
    )
    assert losses["task_loss_after_ttt"] < losses["task_loss_before_ttt"]
    assert {p.name for p in tmp_path.iterdir()} == {
        "mae_natural.png",
        "mae_task_before_ttt.png",
        "mae_task_after_ttt.png",
    }
