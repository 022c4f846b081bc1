"""``python -m ttt_mc.evaluate run=RUN_FOLDER [key=value ...]``: evaluate a trained policy, optionally adapting.

A Hydra app on ``conf/evaluate.yaml`` (:class:`~ttt_mc.evaluation.settings.EvaluateSettings`): evaluation
settings (``episodes=50``, ``adapt=episodic``, ``adapt.every=5``, ``gif.enabled=false``, ...) and scene
overrides of the run's task (``task.env.distractor=size``, ``task.env.lighting=dim``). Writes
``eval/<name>.csv`` (one row per episode), ``eval/<name>.json`` (the summary) and ``eval/<name>.gif`` into the
run folder (:func:`ttt_mc.evaluation.evaluate.evaluate`) and prints the success rate with its 95 % Wilson
interval. Bad input is one ``error:`` line with exit status 2.
"""

from __future__ import annotations

from ttt_mc._cli import hydra_command
from ttt_mc.evaluation.evaluate import evaluate
from ttt_mc.evaluation.settings import USER_ERRORS, EvaluateSettings, evaluation_overrides


def evaluate_and_print(settings: EvaluateSettings) -> None:
    summary = evaluate(settings)
    low, high = summary["success_low"], summary["success_high"]
    print(
        f"{summary['name']}: success {100 * summary['success_rate']:.1f} % [{100 * low:.1f}, {100 * high:.1f}] "
        f"(95 % Wilson, n={summary['episodes']}), mean return {summary['mean_return']:.2f}, "
        f"mean length {summary['mean_length']:.1f}"
    )
    print(f"written: {', '.join(summary['files'])}")


main = hydra_command("evaluate", EvaluateSettings, evaluate_and_print, USER_ERRORS, evaluation_overrides)


if __name__ == "__main__":
    main()
