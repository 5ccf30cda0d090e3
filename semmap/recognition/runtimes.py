"""Runtimes for the recognizer's network: torch itself, ONNX Runtime, OpenVINO.

:class:`semmap.recognition.ImageNetRecognizer` always builds its network with
torch (that is where the weights are loaded and checked). With
``runtime="onnxruntime"`` or ``runtime="openvino"`` it then exports the network,
followed by the softmax and the choice of the object columns, to ONNX with
:func:`torch.onnx.export` and runs that graph on the CPU instead. The
certainties are those of torch within 1e-4 (float32 arithmetic in another order);
OpenVINO is held to float32 (``INFERENCE_PRECISION_HINT``), since on CPUs with
bfloat16 units it would otherwise compute in bfloat16.

The export takes tens of seconds, so the ONNX file is kept in a cache folder,
``$SEMMAP_MODEL_CACHE`` if set, else ``<user cache>/semmap/onnx`` (the user
cache of :func:`pooch.os_cache`, e.g. ``~/.cache/semmap/onnx`` on Linux), under
a name that holds a digest of everything the graph depends on: the model name,
its parameters, the object columns, the input size and the torch version. A
second run with the same network loads the file instead of exporting again.

The packages are optional: ``pip install 'semmap[onnx]'`` or
``pip install 'semmap[openvino]'``.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..exceptions import InputError

__all__ = ["RUNTIMES", "model_cache_dir", "exported_model", "open_runtime"]

#: The runtimes :class:`~semmap.recognition.ImageNetRecognizer` accepts.
RUNTIMES = ("torch", "onnxruntime", "openvino")
#: Environment variable naming the folder of exported models.
CACHE_ENV = "SEMMAP_MODEL_CACHE"
_OPSET = 17
_EXTRAS = {"onnxruntime": ("onnxruntime", "onnx"), "openvino": ("openvino", "openvino")}


def model_cache_dir() -> Path:
    """Folder of the exported ONNX models (see the module notes).

    Examples
    --------
    >>> import os
    >>> os.environ["SEMMAP_MODEL_CACHE"] = "/tmp/semmap-onnx"
    >>> model_cache_dir().as_posix()
    '/tmp/semmap-onnx'
    >>> del os.environ["SEMMAP_MODEL_CACHE"]
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    import pooch

    return Path(pooch.os_cache("semmap")) / "onnx"


def _import(runtime: str):
    module, extra = _EXTRAS[runtime]
    try:
        if runtime == "onnxruntime":
            import onnx  # noqa: F401  (torch.onnx.export needs it)
            import onnxruntime
            return onnxruntime
        import openvino
        return openvino
    except ImportError:
        raise InputError(f"runtime {runtime!r} needs {module}: pip install 'semmap[{extra}]'") from None


def _digest(model_name: str, network, class_indices, input_size) -> str:
    import torch

    h = hashlib.sha256()
    h.update(repr((model_name, tuple(class_indices), tuple(input_size), torch.__version__, _OPSET)).encode())
    for name, tensor in network.state_dict().items():
        h.update(name.encode() + b"\0")
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def exported_model(model_name: str, network, class_indices, input_size) -> Path:
    """The ONNX file of ``softmax(network(images))[:, class_indices]``, exported
    now or found in :func:`model_cache_dir` from an earlier run.

    ``input_size`` is the ``(height, width)`` of the preprocessed images; the
    batch size is free.

    Examples
    --------
    What :class:`~semmap.recognition.ImageNetRecognizer` does with ``runtime="onnxruntime"``:

    >>> import torchvision
    >>> network = torchvision.models.shufflenet_v2_x0_5(weights=None).eval()   # untrained: nothing downloaded
    >>> path = exported_model("shufflenet_v2_x0_5", network, [859, 526], (224, 224))
    >>> path.suffix, path.parent == model_cache_dir()
    ('.onnx', True)
    """
    import torch

    folder = model_cache_dir()
    path = folder / f"{model_name}-{_digest(model_name, network, class_indices, input_size)[:20]}.onnx"
    if path.is_file():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    columns = torch.as_tensor(tuple(class_indices), dtype=torch.long)

    class Certainties(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.network = network

        def forward(self, images):
            return torch.softmax(self.network(images).float(), dim=1)[:, columns]

    example = torch.zeros((1, 3, *input_size))
    handle, tmp = tempfile.mkstemp(dir=folder, suffix=".onnx.part")
    os.close(handle)
    try:
        with warnings.catch_warnings(), torch.inference_mode():
            warnings.simplefilter("ignore")
            torch.onnx.export(Certainties().eval(), (example,), tmp, input_names=["images"],
                              output_names=["certainties"], opset_version=_OPSET, dynamo=False,
                              dynamic_axes={"images": {0: "batch"}, "certainties": {0: "batch"}})
        os.replace(tmp, path)  # whole or not at all: another run never sees half a file
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


class _OnnxRuntimeSession:
    def __init__(self, path: Path):
        ort = _import("onnxruntime")
        self._session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        return self._session.run(None, {"images": batch})[0]


class _OpenVinoModel:
    def __init__(self, path: Path):
        ov = _import("openvino")
        core = ov.Core()
        # the compiled blob is cached beside the ONNX file: a later start skips the compile
        core.set_property({"CACHE_DIR": str(path.parent / "openvino")})
        self._model = core.compile_model(str(path), "CPU", {"INFERENCE_PRECISION_HINT": "f32"})

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        return self._model(batch)[0]


def open_runtime(runtime: str, model_name: str, network, class_indices, input_size):
    """A callable ``batch (N, 3, H, W) float32 -> certainties (N, n)`` running the
    exported network on ``runtime`` (``"onnxruntime"`` or ``"openvino"``).

    Examples
    --------
    >>> import numpy as np, torchvision
    >>> network = torchvision.models.shufflenet_v2_x0_5(weights=None).eval()   # untrained: nothing downloaded
    >>> run = open_runtime("onnxruntime", "shufflenet_v2_x0_5", network, [859, 526], (224, 224))
    >>> run(np.zeros((1, 3, 224, 224), np.float32)).shape
    (1, 2)
    """
    if runtime not in RUNTIMES or runtime == "torch":
        raise InputError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
    _import(runtime)  # a missing package is said before the export, not after
    path = exported_model(model_name, network, class_indices, input_size)
    return _OnnxRuntimeSession(path) if runtime == "onnxruntime" else _OpenVinoModel(path)
