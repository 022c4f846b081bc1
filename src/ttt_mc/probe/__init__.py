"""ttt_mc.probe: linear probes of frozen encoder features on a task's wrist frames (``python -m ttt_mc.probe``)."""

from ttt_mc.probe.features import encoder_features
from ttt_mc.probe.frames import ProbeFrames, collect_probe_frames
from ttt_mc.probe.ridge import RidgeProbe, fit_ridge, r2_score

__all__ = [
    "ProbeFrames",
    "RidgeProbe",
    "collect_probe_frames",
    "encoder_features",
    "fit_ridge",
    "r2_score",
]
