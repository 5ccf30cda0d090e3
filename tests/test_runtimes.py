"""The recognizer's network on ONNX Runtime and OpenVINO: the certainties of torch
within 1e-4, the export made once and found again, clear errors."""
from __future__ import annotations

import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
torchvision = pytest.importorskip("torchvision")

from test_recognition import calibrated_inception, random_images  # noqa: E402

from semmap import runtimes  # noqa: E402
from semmap.exceptions import InputError  # noqa: E402
from semmap.recognition import COLD_OBJECTS, ImageNetRecognizer  # noqa: E402


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    folder = tmp_path_factory.mktemp("exported")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(runtimes.CACHE_ENV, str(folder))
        yield folder


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """A random Inception-v3 whose certainties of the 18 objects reach a few percent
    and depend on the image, as a trained network's do: batch-norm statistics of the
    test images, a scaled random classifier, the objects' own classes raised by 4."""
    model = calibrated_inception(0)
    fc, model.fc = model.fc, torch.nn.Identity()
    with torch.no_grad():
        preprocess = torchvision.models.Inception_V3_Weights.IMAGENET1K_V1.transforms()
        features = model(torch.stack([preprocess(torch.from_numpy(im).permute(2, 0, 1))
                                      for im in random_images(4, seed=7, shape=(480, 640, 3))]))
        generator = torch.Generator().manual_seed(3)
        fc.weight.copy_(torch.randn(fc.weight.shape, generator=generator) * 2.0 / (features.norm(dim=1).mean()))
        fc.bias.zero_()
        fc.bias[list(COLD_OBJECTS.values())] = 4.0
    model.fc = fc
    path = tmp_path_factory.mktemp("weights") / "inception_objects.pt"
    torch.save(model.state_dict(), path)
    return path


@pytest.fixture(scope="module")
def frames():
    return random_images(6, seed=11, shape=(480, 640, 3))


@pytest.fixture(scope="module")
def torch_certainties(weights, frames):
    return ImageNetRecognizer(weights=weights, batch_size=4)(frames)


@pytest.mark.parametrize("runtime", ["onnxruntime", "openvino"])
def test_certainties_equal_torchs_within_1e4(runtime, cache, weights, frames, torch_certainties):
    pytest.importorskip(runtime)
    recognizer = ImageNetRecognizer(weights=weights, batch_size=4, runtime=runtime)
    found = recognizer(frames)  # a full batch of 4 and a partial one of 2
    assert found.shape == torch_certainties.shape == (6, 18)
    assert torch_certainties.max() > 0.01  # certainties a 1e-4 difference would show in
    assert np.ptp(torch_certainties, axis=0).max() > 1e-3  # they depend on the image
    np.testing.assert_allclose(found, torch_certainties, rtol=0, atol=1e-4)
    assert f"runtime={runtime!r}" in repr(recognizer)


def test_export_is_made_once_and_found_again(cache, weights, frames, torch_certainties, monkeypatch):
    pytest.importorskip("onnxruntime")
    ImageNetRecognizer(weights=weights, runtime="onnxruntime")
    exported = sorted(cache.glob("*.onnx"))
    assert len(exported) == 1 and exported[0].name.startswith("inception_v3-")
    assert not list(cache.glob("*.part"))

    def no_export(*args, **kwargs):
        raise AssertionError("exported again")

    monkeypatch.setattr(torch.onnx, "export", no_export)
    again = ImageNetRecognizer(weights=weights, runtime="onnxruntime", batch_size=6)
    np.testing.assert_allclose(again(frames), torch_certainties, rtol=0, atol=1e-4)
    # other objects are another graph: exported anew, beside the first
    monkeypatch.undo()
    ImageNetRecognizer(weights=weights, objects=["toaster", "desk"], runtime="onnxruntime")
    assert len(list(cache.glob("*.onnx"))) == 2


def test_runtime_errors(weights, monkeypatch):
    with pytest.raises(InputError, match="runtime must be one of torch, onnxruntime, openvino, got 'tensorrt'"):
        ImageNetRecognizer(weights=weights, runtime="tensorrt")
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # as if it were not installed
    with pytest.raises(InputError, match=r"runtime 'onnxruntime' needs onnxruntime: pip install 'semmap\[onnx\]'"):
        ImageNetRecognizer(weights=weights, runtime="onnxruntime")
    monkeypatch.setitem(sys.modules, "openvino", None)
    with pytest.raises(InputError, match=r"pip install 'semmap\[openvino\]'"):
        ImageNetRecognizer(weights=weights, runtime="openvino")
