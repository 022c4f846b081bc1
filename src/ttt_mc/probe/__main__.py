"""``python -m ttt_mc.probe task=franka_reach``: what frozen encoder features tell a linear read-out.

Held-out wrist frames (``probe/frames.py``) are encoded by three or four encoders: the packaged one
(``encoder.checkpoint``), a randomly initialised one, and the packaged one after ``ttt.rounds`` rounds of
the training loop's ``TTTHook`` on the fitting frames. The other ``ttt.*`` keys are the hook's settings, named as
``method.ttt``'s (``steps``, ``optimizer``, ``mask_ratio``, ``trainable``, ``anchor``, ...): one probe command
measures one TTT variant. ``run=RUN_FOLDER`` adds the encoder a training run ended with: for ``method=ttt``, what
the training loop's own TTT rounds did to the packaged encoder. For the cls token, the mean of the patch tokens and
all patch tokens side by side (``patch_grid``), ridge regressions (penalty chosen on a validation split of
the fitting frames, by env) predict whether the task's object is in view (``target``: Reach's goal, Pick's and
Move's object, Cabinet's drawer handle; ``target=goal`` for Move's goal sphere), its image position (u, v; fitted
and scored on frames where it is in view) and the task part of the oracle state. Scores are R^2 on frames of
other episodes (another env seed). A last row probes the raw pixels, averaged over a ``pixel_grid`` x
``pixel_grid`` grid: what a linear read-out finds with no encoder at all. Scene overrides of the task
(``+task.env.lighting=dim``) apply to every frame, those the TTT rounds adapt on included: what the features keep of
the object under a test-time shift, and whether TTT on the shifted frames gives it back. ``transfer`` (scene
options) adds the transfer probe: the read-outs fitted on the task's scene, scored on frames of the shifted one, as a
policy head fitted before a shift meets it after. ``augments`` adds, for each training-time augmentation named, the
packaged encoder's cls read-out fitted on the fitting frames and one augmented view of each (``probe/augmented.py``).
"""

from __future__ import annotations

from ttt_mc._cli import hydra_command
from ttt_mc.probe.settings import ProbeConfig
from ttt_mc.probe.study import run


def probe(cfg: ProbeConfig) -> None:
    """The study (:func:`ttt_mc.probe.study.run`), which prints its tables as it goes; the job keeps this module's
    name (Hydra names it after the function it runs)."""
    run(cfg)


main = hydra_command("probe", ProbeConfig, probe)


if __name__ == "__main__":
    main()
