"""Object recognition: images -> object certainties in [0, 1] (docs/method.md, section 1).

An *object recognizer* turns a batch of images into an ``(N, n)`` array of
certainties, one column per object of a fixed list (:class:`ObjectRecognizer`).
The published setup is an ImageNet Inception-v3 whose certainty for an object is the
softmax probability of one ImageNet class, for the 18 objects of the COLD-semCTG
data (:data:`COLD_OBJECTS`); :class:`ImageNetRecognizer` implements it for any
torchvision classification model.

This module imports torch and torchvision only when an :class:`ImageNetRecognizer`
is created (``pip install semmap[vision]``); the rest of semmap never needs them.

Examples
--------
Any object with ``object_names`` and a ``__call__`` returning certainties is a
recognizer; :func:`recognize_frames` runs one over a stream of frames:

>>> import numpy as np
>>> from semmap.io.sources import Frame
>>> class Brightness:
...     object_names = ("bright",)
...     def __call__(self, images):
...         return np.array([[np.asarray(im).mean() / 255.0] for im in images])
>>> frames = [Frame(0.0, np.zeros(2), image=np.full((4, 4, 3), 255, np.uint8)),
...           Frame(1.0, np.ones(2), image=np.zeros((4, 4, 3), np.uint8))]
>>> [f.objects.tolist() for f in recognize_frames(frames, Brightness())]
[[1.0], [0.0]]
"""
from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..core.validation import existing_file
from ..exceptions import InputError, ModelFileError

__all__ = [
    "COLD_OBJECTS",
    "ObjectRecognizer",
    "ImageNetRecognizer",
    "recognize_frames",
]

#: The 18 objects of COLD-semCTG (their names as the data set spells them, in its
#: column order) and the ImageNet-1k class index each one reads. The class names in
#: torchvision's list are: window shade, bookcase, electric fan, studio couch,
#: washbasin, soap dispenser, toilet seat, photocopier, monitor, desktop computer,
#: desk, dining table, barber chair, bannister, microwave, stove, dishwasher, toaster.
COLD_OBJECTS: dict[str, int] = {
    "window_shade": 905,
    "bookcase": 453,
    "eletric_fan": 545,
    "studio_couch": 831,
    "washbasin": 896,
    "soap_dispenser": 804,
    "toilet_seat": 861,
    "photocopier": 713,
    "monitor": 664,
    "desktop_computer": 527,
    "desk": 526,
    "dining_table": 532,
    "barber_chair": 423,
    "bannister": 421,
    "microwave": 651,
    "stove": 827,
    "dishwasher": 534,
    "toaster": 859,
}

# Constructor arguments torchvision's builders set when they load their pretrained
# weights; a local weights file for these models is loaded into the same graph.
_PRETRAINED_KWARGS: dict[str, dict[str, Any]] = {
    "inception_v3": {"aux_logits": True, "transform_input": True, "init_weights": False},
    "googlenet": {"aux_logits": True, "transform_input": True, "init_weights": False},
}
# Auxiliary classifier branches: unused at inference, so optional in a weights file.
_AUX_PREFIXES = ("AuxLogits.", "aux1.", "aux2.")


@runtime_checkable
class ObjectRecognizer(Protocol):
    """What semmap needs of an object recognizer.

    Attributes
    ----------
    object_names : tuple of str
        The n objects, in column order.

    Methods
    -------
    __call__(images)
        For a batch of N images (PIL images or ``(H, W, 3)`` uint8 arrays) return an
        ``(N, n)`` float array of certainties in [0, 1].

    Examples
    --------
    Any object with ``object_names`` and this ``__call__`` will do, e.g. a fixed rule:

    >>> import numpy as np
    >>> class Brightness:
    ...     object_names = ("light", "dark")
    ...     def __call__(self, images):
    ...         level = np.array([np.asarray(im).mean() / 255.0 for im in images])
    ...         return np.column_stack([level, 1.0 - level])
    >>> isinstance(Brightness(), ObjectRecognizer)
    True
    >>> Brightness()([np.full((4, 4, 3), 255, np.uint8)]).tolist()
    [[1.0, 0.0]]
    """

    object_names: tuple[str, ...]

    def __call__(self, images: Sequence[Any]) -> np.ndarray: ...


def recognize_frames(
    frames: Iterable[Any], recognizer: ObjectRecognizer, batch_size: int = 32, keep_images: bool = False
) -> Iterator[Any]:
    """Fill in the object vector of each frame that has an image.

    Frames (see :class:`semmap.io.sources.Frame`) are collected in batches of
    ``batch_size`` images, recognized together and yielded in their original order,
    with ``objects`` set and, unless ``keep_images``, ``image`` dropped to save
    memory. Frames that already have objects and no image pass through unchanged.

    Raises
    ------
    InputError
        A frame with neither image nor objects, or a recognizer answer of the wrong
        shape or outside [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.io.sources import Frame
    >>> class Brightness:
    ...     object_names = ("light",)
    ...     def __call__(self, images):
    ...         return np.array([[np.asarray(im).mean() / 255.0] for im in images])
    >>> frames = [Frame(0.0, np.zeros(2), image=np.full((4, 4, 3), 51, np.uint8))]
    >>> [(f.objects.tolist(), f.image) for f in recognize_frames(frames, Brightness())]
    [([0.2], None)]
    """
    if not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
        raise InputError(f"batch_size must be a positive integer, got {batch_size!r}")
    n_objects = len(recognizer.object_names)
    pending: list[Any] = []

    def flush() -> Iterator[Any]:
        images = [frame.image for frame in pending if frame.image is not None]
        if images:
            certainties = np.asarray(recognizer(images), dtype=np.float64)
            if certainties.shape != (len(images), n_objects):
                raise InputError(
                    f"recognizer returned shape {certainties.shape} for {len(images)} images "
                    f"and {n_objects} objects"
                )
            if not np.all((certainties >= 0.0) & (certainties <= 1.0)):
                raise InputError("recognizer returned certainties outside [0, 1] (or NaN)")
            rows = iter(certainties)
        for frame in pending:
            if frame.image is None:
                yield frame
            else:
                yield dataclasses.replace(frame, objects=next(rows).copy(),
                                          image=frame.image if keep_images else None)
        pending.clear()

    in_batch = 0
    for frame in frames:
        if frame.image is None and frame.objects is None:
            raise InputError(f"frame {getattr(frame, 'origin', '') or frame!r} has neither an image nor objects")
        pending.append(frame)
        if frame.image is not None:
            in_batch += 1
        if in_batch == batch_size:
            yield from flush()
            in_batch = 0
    yield from flush()


def _import_torch():
    try:
        import torch
        import torchvision
    except ImportError:
        raise ImportError(
            "ImageNetRecognizer needs torch and torchvision: pip install semmap[vision] "
            "(or pip install torch torchvision pillow)"
        ) from None
    return torch, torchvision


def _normalise_class_name(name: str) -> str:
    return " ".join(name.replace("_", " ").replace("-", " ").lower().split())


def _resolve_objects(objects, categories: Sequence[str]) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """Object names and ImageNet class indices for the ``objects`` argument."""
    if objects is None:
        return tuple(COLD_OBJECTS), tuple(COLD_OBJECTS.values())
    if isinstance(objects, str):
        raise InputError("objects must be a list of class names (or a mapping name -> class), not a string")
    if isinstance(objects, Mapping):
        pairs = list(objects.items())
    else:
        pairs = [(str(item) if not isinstance(item, (int, np.integer)) else None, item) for item in objects]
    if not pairs:
        raise InputError("objects: empty list")
    lookup: dict[str, list[int]] = {}
    for index, category in enumerate(categories):
        lookup.setdefault(_normalise_class_name(category), []).append(index)
    names, indices, unknown = [], [], []
    for name, wanted in pairs:
        if isinstance(wanted, (int, np.integer)) and not isinstance(wanted, bool):
            index = int(wanted)
            if not 0 <= index < len(categories):
                raise InputError(f"objects: class index {index} is outside 0..{len(categories) - 1}")
        elif isinstance(wanted, str):
            if wanted in COLD_OBJECTS:  # the data set's own names, e.g. "eletric_fan"
                index = COLD_OBJECTS[wanted]
            else:
                found = lookup.get(_normalise_class_name(wanted), [])
                if not found:
                    unknown.append(wanted)
                    continue
                if len(found) > 1:
                    raise InputError(
                        f"objects: ImageNet class name {wanted!r} is ambiguous (classes "
                        f"{found}); give the class index instead"
                    )
                index = found[0]
        else:
            raise InputError(f"objects: expected a class name or index, got {wanted!r}")
        names.append(name if name is not None else categories[index].replace(" ", "_"))
        indices.append(index)
    if unknown:
        hints = []
        for name in unknown:
            key = _normalise_class_name(name)
            close = [c for c in categories if key and (key in c.lower() or c.lower() in key)][:5]
            hints.append(f"{name!r}" + (f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""))
        raise InputError(
            f"objects: unknown ImageNet class name(s): {'; '.join(hints)}. Names are those of "
            f"torchvision's ImageNet-1k category list (case, '_' and ' ' are not significant)"
        )
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise InputError(f"objects: duplicate object names {duplicated}")
    return tuple(names), tuple(indices)


def _extract_state_dict(checkpoint: Any, path: Path) -> dict[str, Any]:
    import torch

    state = checkpoint
    if isinstance(checkpoint, Mapping):
        for key in ("state_dict", "model_state_dict", "model"):
            if key in checkpoint and isinstance(checkpoint[key], Mapping):
                state = checkpoint[key]
                break
    if not isinstance(state, Mapping) or not state or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise ModelFileError(
            f"{path}: not a model state_dict (expected a mapping of parameter names to tensors, "
            f"or a checkpoint dict with a 'state_dict' entry)"
        )
    # torch keeps per-module versions in ``_metadata``; some models (mnasnet, ...)
    # need it to load, so it must survive the copy and the prefix stripping
    metadata = getattr(state, "_metadata", None)
    if all(k.startswith("module.") for k in state):  # saved from DataParallel
        state = {k[len("module."):]: v for k, v in state.items()}
        if metadata is not None:
            metadata = type(metadata)(("" if k == "module" else k[len("module."):], v)
                                      for k, v in metadata.items() if k == "module" or k.startswith("module."))
    from collections import OrderedDict

    out = OrderedDict(state)
    if metadata is not None:
        out._metadata = metadata
    return out


class ImageNetRecognizer:
    """Object certainties from an ImageNet-1k classifier of torchvision.

    The certainty of an object is the softmax probability (over the 1000 ImageNet
    classes) of the ImageNet class chosen for it. Images are preprocessed the model's
    own way (its pretrained weights' ``transforms()``: resize, center crop, scaling
    to [0, 1] and ImageNet normalization).

    Parameters
    ----------
    model : str
        Name of a torchvision classification model, as for
        :func:`torchvision.models.get_model` (``"inception_v3"``, ``"resnet50"``,
        ``"efficientnet_b0"``, ...). Default: Inception-v3, as published.
    objects : sequence or mapping, optional
        The objects to report, in column order. Default: the 18 objects of
        COLD-semCTG (:data:`COLD_OBJECTS`). Items are ImageNet class names from
        torchvision's category list (case-insensitive, ``_`` or space;
        e.g. ``["toaster", "window shade"]``), the data set's own names
        (``"eletric_fan"``), or class indices; a mapping ``{object name: class name
        or index}`` chooses the names the objects get.
    weights : str, Path or None
        ``None`` or ``"DEFAULT"``: torchvision's pretrained weights for ``model``
        (downloaded by torchvision into its cache when the machine can). The name of
        another of the model's torchvision weights (e.g. ``"IMAGENET1K_V2"``) also
        works. Otherwise a local file saved with :func:`torch.save`: a state_dict, or
        a checkpoint dict with a ``"state_dict"`` entry (prefixes ``module.`` are
        removed). A local file is preprocessed with the transforms of the model's
        default weights (no download needed).
    device : str
        ``"cpu"``, ``"cuda"``, ``"cuda:1"``, ... or ``"auto"`` (CUDA when available).
    batch_size : int
        Images per forward pass.
    runtime : {"torch", "onnxruntime", "openvino"}
        What runs the network: torch itself (default), or its ONNX export on ONNX
        Runtime or OpenVINO (CPU only; certainties equal to torch's within 1e-4;
        the export is cached, see :mod:`semmap.recognition.runtimes`).

    Raises
    ------
    InputError
        Unknown model or object name, bad device or batch size; pretrained weights
        that cannot be downloaded (the message suggests ``--weights FILE``).
    ModelFileError
        A weights file that is missing, unreadable, corrupt, or does not fit the model.
    ImportError
        torch or torchvision is not installed.

    Attributes
    ----------
    object_names : tuple of str
    class_indices : tuple of int
        ImageNet class index read by each column.
    categories : tuple of str
        The model's 1000 ImageNet class names.

    Examples
    --------
    Online, torchvision downloads the pretrained weights; here a local file of
    (untrained) weights stands in for them:

    >>> import tempfile, pathlib, numpy as np, torch, torchvision
    >>> weights = pathlib.Path(tempfile.mkdtemp()) / "shufflenet.pt"
    >>> torch.save(torchvision.models.shufflenet_v2_x0_5(weights=None).state_dict(), weights)
    >>> recognizer = ImageNetRecognizer("shufflenet_v2_x0_5", objects=["toaster", "desk"], weights=weights)
    >>> recognizer.object_names
    ('toaster', 'desk')
    >>> recognizer([np.zeros((64, 64, 3), np.uint8)]).shape
    (1, 2)
    """

    def __init__(
        self,
        model: str = "inception_v3",
        objects: Sequence[str | int] | Mapping[str, str | int] | None = None,
        weights: str | os.PathLike | None = None,
        device: str = "cpu",
        batch_size: int = 32,
        runtime: str = "torch",
    ):
        from .runtimes import RUNTIMES

        if runtime not in RUNTIMES:
            raise InputError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
        torch, torchvision = _import_torch()
        from torchvision import models

        if not isinstance(batch_size, (int, np.integer)) or isinstance(batch_size, bool) or batch_size < 1:
            raise InputError(f"batch_size must be a positive integer, got {batch_size!r}")
        self.batch_size = int(batch_size)
        available = models.list_models(module=models)
        if model not in available:
            raise InputError(
                f"unknown torchvision classification model {model!r}; available: {', '.join(available)}"
            )
        self.model_name = model
        weights_enum = models.get_model_weights(model)
        default_weights = weights_enum.DEFAULT
        self.categories: tuple[str, ...] = tuple(default_weights.meta["categories"])
        if len(self.categories) != 1000:
            raise InputError(f"model {model!r}: its default weights have {len(self.categories)} classes, not ImageNet-1k")
        self.object_names, self.class_indices = _resolve_objects(objects, self.categories)
        self.device = self._device(torch, device)

        named_weights = None
        if weights is None or (isinstance(weights, str) and weights == "DEFAULT"):
            named_weights = default_weights
        elif isinstance(weights, str) and weights in weights_enum.__members__ and not Path(weights).exists():
            named_weights = weights_enum[weights]
        if named_weights is not None:
            self.weights = f"{named_weights} ({named_weights.url})"
            self._transform = named_weights.transforms()
            network = self._pretrained(models, model, named_weights)
        else:
            path = Path(weights)
            self.weights = str(path)
            self._transform = default_weights.transforms()
            network = self._from_file(torch, models, model, path)
        self._torch = torch
        self._model = network.to(self.device).eval()
        self.runtime = runtime
        self._exported = None
        if runtime != "torch":
            from .runtimes import open_runtime

            if self.device.type != "cpu":
                raise InputError(f"runtime {runtime!r} runs on the CPU; use device='cpu' (or runtime='torch')")
            crop = tuple(self._transform.crop_size)
            self._exported = open_runtime(runtime, model, self._model, self.class_indices,
                                          crop * 2 if len(crop) == 1 else crop)

    # ---- construction helpers

    @staticmethod
    def _device(torch, device):
        if device == "auto":
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        try:
            resolved = torch.device(device)
        except (RuntimeError, TypeError) as exc:
            raise InputError(f"device {device!r} is not a torch device ({exc})") from None
        if resolved.type == "cuda" and not torch.cuda.is_available():
            raise InputError(f"device {device!r} requested but CUDA is not available here; use device='cpu'")
        return resolved

    @staticmethod
    def _pretrained(models, model: str, named_weights):
        try:
            return models.get_model(model, weights=named_weights)
        except (OSError, RuntimeError, ValueError) as exc:
            # URLError and HTTPError are OSErrors; a hash mismatch is a RuntimeError.
            raise InputError(
                f"could not get the pretrained weights {named_weights} for {model} from "
                f"{named_weights.url} ({type(exc).__name__}: {exc}). On a machine without "
                f"internet access, download that file elsewhere and pass it with "
                f"--weights FILE (weights=FILE)"
            ) from None

    @staticmethod
    def _from_file(torch, models, model: str, path: Path):
        existing_file(path, "weights file", ModelFileError)
        try:
            checkpoint = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:  # zip/pickle/EOF errors, depending on the damage
            raise ModelFileError(
                f"{path}: not a readable PyTorch weights file, it may be truncated or corrupt "
                f"({type(exc).__name__}: {exc})"
            ) from None
        state = _extract_state_dict(checkpoint, path)
        network = models.get_model(model, weights=None, **_PRETRAINED_KWARGS.get(model, {}))
        try:
            result = network.load_state_dict(state, strict=False)
        except RuntimeError as exc:  # shape mismatches
            raise ModelFileError(f"{path}: weights do not fit model {model}: {exc}") from None
        missing = [k for k in result.missing_keys if not k.startswith(_AUX_PREFIXES)]
        if missing or result.unexpected_keys:
            parts = []
            if missing:
                parts.append(f"{len(missing)} missing (e.g. {', '.join(missing[:3])})")
            if result.unexpected_keys:
                parts.append(f"{len(result.unexpected_keys)} unexpected "
                             f"(e.g. {', '.join(result.unexpected_keys[:3])})")
            raise ModelFileError(f"{path}: weights do not fit model {model}: parameters {'; '.join(parts)}")
        return network

    # ---- recognition

    def _as_tensor(self, image, index: int):
        torch = self._torch
        if hasattr(image, "convert") and hasattr(image, "size"):  # PIL image
            array = np.asarray(image.convert("RGB"))
        else:
            array = np.asarray(image)
            if array.dtype != np.uint8:
                raise InputError(f"image {index}: expected uint8 pixels, got dtype {array.dtype}")
            if array.ndim == 2:
                array = np.repeat(array[:, :, None], 3, axis=2)
            elif array.ndim == 3 and array.shape[2] == 4:
                array = array[:, :, :3]
            elif array.ndim == 3 and array.shape[2] == 1:
                array = np.repeat(array, 3, axis=2)
            if array.ndim != 3 or array.shape[2] != 3:
                raise InputError(f"image {index}: expected an (H, W, 3) RGB array, got shape {array.shape}")
        if array.shape[0] == 0 or array.shape[1] == 0:
            raise InputError(f"image {index}: empty image of shape {array.shape}")
        tensor = torch.from_numpy(np.array(array, dtype=np.uint8, order="C")).permute(2, 0, 1)
        return self._transform(tensor)

    def __call__(self, images) -> np.ndarray:
        """Certainties ``(N, n)`` in [0, 1] for a batch of N images.

        ``images`` is a sequence of PIL images or ``(H, W, 3)`` uint8 arrays (``(H, W)``
        grayscale and ``(H, W, 4)`` RGBA arrays are accepted too), or an
        ``(N, H, W, 3)`` uint8 array.
        """
        torch = self._torch
        if isinstance(images, np.ndarray):
            if images.ndim != 4:
                raise InputError(
                    f"images: an array batch must be (N, H, W, 3), got shape {images.shape}; "
                    f"for a single image pass [image]"
                )
        elif hasattr(images, "convert"):
            raise InputError("images: expected a batch; for a single image pass [image]")
        images = list(images)
        n = len(images)
        out = np.empty((n, len(self.class_indices)), dtype=np.float64)
        columns = torch.as_tensor(self.class_indices, dtype=torch.long)
        with torch.inference_mode():
            for start in range(0, n, self.batch_size):
                chunk = images[start:start + self.batch_size]
                batch = torch.stack([self._as_tensor(im, start + k) for k, im in enumerate(chunk)])
                if self._exported is not None:
                    out[start:start + len(chunk)] = self._exported(batch.numpy())
                    continue
                logits = self._model(batch.to(self.device))
                if not isinstance(logits, torch.Tensor):  # e.g. InceptionOutputs in train mode
                    logits = logits[0]
                probabilities = torch.softmax(logits.float(), dim=1)[:, columns.to(logits.device)]
                out[start:start + len(chunk)] = probabilities.double().cpu().numpy()
        return np.clip(out, 0.0, 1.0)

    def __repr__(self) -> str:
        return (f"ImageNetRecognizer(model={self.model_name!r}, {len(self.object_names)} objects, "
                f"weights={self.weights!r}, device={str(self.device)!r}, runtime={self.runtime!r})")
