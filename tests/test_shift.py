"""The distribution-shift report: TTT on task frames lowers the held-out task reconstruction loss."""

import pytest

from ttt_mc.training import shift


def test_ttt_lowers_the_heldout_task_loss_and_writes_grids(tmp_path, capsys):
    shift.main(["image_size=32", "frames=64", "rounds=3", "steps=4", "optimizer=adam", f"out={tmp_path}"])
    printed = dict(line.split("=") for line in capsys.readouterr().out.split())
    losses = {name: float(value) for name, value in printed.items()}
    assert set(losses) == {"natural_loss", "task_loss_before_ttt", "task_loss_after_ttt"}
    assert losses["task_loss_after_ttt"] < losses["task_loss_before_ttt"]
    assert {p.name for p in tmp_path.iterdir()} == {
        "mae_natural.png",
        "mae_task_before_ttt.png",
        "mae_task_after_ttt.png",
    }


@pytest.mark.parametrize(
    ("argument", "message"),
    [
        ("optimizer=lbfgs", "optimizer='lbfgs': expected one of sgd, adam, adamw"),
        ("rounds=0", "rounds=0: expected a positive integer"),
        ("task=franka_nap", "task=franka_nap: unknown task; expected one of"),
    ],
)
def test_bad_settings_are_one_error_line_before_anything_is_written(tmp_path, capsys, argument, message):
    with pytest.raises(SystemExit) as exit_info:
        shift.main([argument, f"out={tmp_path / 'grids'}"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "grids").exists()
