"""surgpath.skill: the skill networks (expert vs novice), their training, store and export.

- :class:`SkillNetConfig`, :class:`TrainConfig` (:mod:`.config`): architecture and training.
- :func:`build_network` (:mod:`.model`): ``fftcnn`` (the paper's CNN on the FFT) or ``fcn``
  (a time-domain fully-convolutional judge, :mod:`.fcn`); ``forward(x) -> logits``,
  ``features(x) -> OrderedDict`` of hidden maps and ``"latent"``.
- :class:`SkillModel` (:mod:`.skillmodel`): network + channels, rate, window, stride,
  normalisation; ``window_tensor`` (differentiable), ``expert_probability``, ``assess``.
- :func:`train_model`, :func:`run_protocol` (:mod:`.train`): training and LOUO/LOSO/k-fold.
- :func:`save_model`, :func:`load_model` (:mod:`.store`); :func:`export_onnx`
  (:mod:`.onnx_export`); :class:`IndicatorBaseline` (:mod:`.baseline`).
"""

from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import FFTCNN, SkillNetwork, build_network
from surgpath.skill.skillmodel import SkillModel, prepare_trial, trial_scale, window_starts

__all__ = [
    "FFTCNN",
    "SkillModel",
    "SkillNetConfig",
    "SkillNetwork",
    "TrainConfig",
    "build_network",
    "export_onnx",
    "load_model",
    "prepare_trial",
    "run_protocol",
    "save_model",
    "train_model",
    "trial_scale",
    "window_starts",
]


def __getattr__(name: str):  # lazy: keep `import surgpath.skill` light
    if name in ("train_model", "run_protocol"):
        from surgpath.skill import train

        return getattr(train, name)
    if name in ("save_model", "load_model"):
        from surgpath.skill import store

        return getattr(store, name)
    if name == "export_onnx":
        from surgpath.skill.onnx_export import export_onnx

        return export_onnx
    raise AttributeError(name)
