"""Tests of semmap.recognition with a real Inception-v3 graph and weights made here.

Pretrained weights cannot be downloaded in the test environment, so every weights
file is created by the test: a torchvision Inception-v3 with random weights, and one
whose classifier ignores the image (zero weights, known biases) so that the expected
softmax probabilities of every ImageNet class are known exactly.
"""
from __future__ import annotations

import subprocess
import sys
import urllib.error

import numpy as np
import pytest

torch = pytest.importorskip("torch")
torchvision = pytest.importorskip("torchvision")
from torchvision.models import Inception_V3_Weights  # noqa: E402

from semmap.exceptions import InputError, ModelFileError  # noqa: E402
from semmap.recognition import (  # noqa: E402
    COLD_OBJECTS,
    ImageNetRecognizer,
    ObjectRecognizer,
    recognize_frames,
)
from semmap.io.sources import Frame  # noqa: E402

CATEGORIES = Inception_V3_Weights.IMAGENET1K_V1.meta["categories"]

#: Tolerance on the network's float32 output (softmax certainties of about 1e-3 here).
#: Its last bits differ between CPUs (instruction sets, thread counts, batch sizes:
#: 3e-6 relative measured between 1 and 2 threads), so exact or 1e-6 comparisons fail
#: on other machines; different images differ by 10 % and more, far above this.
NETWORK_TOLERANCE = {"rtol": 1e-4, "atol": 1e-6}


def random_images(n: int, seed: int = 0, shape=(48, 64, 3)) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, size=shape, dtype=np.uint8) for _ in range(n)]


def inception(seed: int):
    torch.manual_seed(seed)
    return torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=False)


@pytest.fixture(scope="module")
def known_bias():
    return torch.linspace(-4.0, 4.0, 1000)[torch.randperm(1000, generator=torch.Generator().manual_seed(1))]


@pytest.fixture(scope="module")
def constant_weights(tmp_path_factory, known_bias):
    """A checkpoint dict whose classifier ignores the image: logits == known_bias."""
    model = inception(0)
    with torch.no_grad():
        model.fc.weight.zero_()
        model.fc.bias.copy_(known_bias)
    path = tmp_path_factory.mktemp("weights") / "constant.pth"
    torch.save({"epoch": 3, "state_dict": model.state_dict()}, path)
    return path


def calibrated_inception(seed: int):
    """A random Inception-v3 whose batch-norm statistics fit the test images.

    A random network's features otherwise collapse to nearly the same vector for
    every image (or explode); with statistics taken from images like those of the
    tests, its output depends on the image, as a trained network's does.
    """
    torch.manual_seed(seed)
    model = torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=False,
                                            transform_input=True)
    for module in model.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.momentum = None  # running statistics := those of the batch
    preprocess = Inception_V3_Weights.IMAGENET1K_V1.transforms()
    images = random_images(3, seed=100) + random_images(3, seed=101, shape=(120, 200, 3))
    batch = torch.stack([preprocess(torch.from_numpy(im).permute(2, 0, 1)) for im in images])
    model.train()
    with torch.no_grad():
        model(batch)
    return model.eval()


@pytest.fixture(scope="module")
def random_weights(tmp_path_factory):
    """A plain state_dict of a randomly initialised Inception-v3."""
    path = tmp_path_factory.mktemp("weights") / "random.pt"
    torch.save(calibrated_inception(0).state_dict(), path)
    return path


@pytest.fixture(scope="module")
def constant_recognizer(constant_weights):
    return ImageNetRecognizer(weights=constant_weights)


@pytest.fixture(scope="module")
def random_recognizer(random_weights):
    return ImageNetRecognizer(weights=random_weights, batch_size=2)


# --------------------------------------------------------------------------- the class mapping


def test_cold_objects_read_the_right_imagenet_classes():
    expected = {
        "window_shade": "window shade", "bookcase": "bookcase", "eletric_fan": "electric fan",
        "studio_couch": "studio couch", "washbasin": "washbasin", "soap_dispenser": "soap dispenser",
        "toilet_seat": "toilet seat", "photocopier": "photocopier", "monitor": "monitor",
        "desktop_computer": "desktop computer", "desk": "desk", "dining_table": "dining table",
        "barber_chair": "barber chair", "bannister": "bannister", "microwave": "microwave",
        "stove": "stove", "dishwasher": "dishwasher", "toaster": "toaster",
    }
    assert list(COLD_OBJECTS) == list(expected)  # the data set's column order
    for name, index in COLD_OBJECTS.items():
        assert CATEGORIES[index] == expected[name], name
    assert len(set(COLD_OBJECTS.values())) == 18


def test_column_k_is_the_softmax_of_class_k(constant_recognizer, known_bias):
    recognizer = constant_recognizer
    assert isinstance(recognizer, ObjectRecognizer)
    assert recognizer.object_names == tuple(COLD_OBJECTS)
    assert recognizer.class_indices == tuple(COLD_OBJECTS.values())
    probabilities = torch.softmax(known_bias.double(), dim=0).numpy()
    out = recognizer(random_images(3))
    assert out.shape == (3, 18) and out.dtype == np.float64
    expected = probabilities[list(COLD_OBJECTS.values())]
    for row in out:
        np.testing.assert_allclose(row, expected, **NETWORK_TOLERANCE)


def test_custom_objects_by_name_index_and_mapping(constant_weights, known_bias):
    probabilities = torch.softmax(known_bias.double(), dim=0).numpy()
    recognizer = ImageNetRecognizer(objects=["Toaster", "window_shade", "eletric_fan", "golden retriever", 0],
                                    weights=constant_weights)
    assert recognizer.object_names == ("Toaster", "window_shade", "eletric_fan", "golden retriever", "tench")
    assert recognizer.class_indices == (859, 905, 545, 207, 0)
    [row] = recognizer([random_images(1)[0]])
    np.testing.assert_allclose(row, probabilities[[859, 905, 545, 207, 0]], **NETWORK_TOLERANCE)

    renamed = ImageNetRecognizer(objects={"kettle": "teapot", "fridge": 760}, weights=constant_weights)
    assert renamed.object_names == ("kettle", "fridge")
    assert CATEGORIES[renamed.class_indices[0]] == "teapot"
    assert CATEGORIES[760] == "refrigerator"


@pytest.mark.parametrize("objects, message", [
    (["toaster", "toastr"], r"unknown ImageNet class name\(s\): 'toastr'"),
    (["fan"], r"'fan' \(did you mean 'electric fan'"),
    ([1000], r"class index 1000 is outside 0\.\.999"),
    ("toaster", r"not a string"),
    ([], r"empty list"),
    (["toaster", 859], r"duplicate object names \['toaster'\]"),
    ([2.5], r"expected a class name or index, got 2\.5"),
])
def test_bad_object_names(objects, message, random_weights):
    with pytest.raises(InputError, match=message):
        ImageNetRecognizer(objects=objects, weights=random_weights)


# --------------------------------------------------------------------------- images and preprocessing


def test_output_shape_range_and_batching(random_recognizer):
    images = random_images(5, seed=3)
    out = random_recognizer(images)  # batch_size=2: three forward passes
    assert out.shape == (5, 18)
    assert np.all(out >= 0.0) and np.all(out <= 1.0)
    assert np.all(out.sum(axis=1) < 1.0)  # 18 of 1000 probabilities
    assert not np.allclose(out[0], out[1])  # the image matters with random weights
    np.testing.assert_allclose(random_recognizer(images[3:4])[0], out[3], **NETWORK_TOLERANCE)
    assert random_recognizer([]).shape == (0, 18)


def test_preprocessing_is_the_models_own(random_recognizer, random_weights):
    """Resize to 342, center-crop 299, ImageNet normalisation, Inception's transform_input."""
    image = random_images(1, seed=7, shape=(120, 200, 3))[0]
    reference = torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=False,
                                                transform_input=True)
    reference.load_state_dict(torch.load(random_weights, weights_only=True))
    reference.eval()
    tensor = torch.from_numpy(image).permute(2, 0, 1)
    tensor = torchvision.transforms.functional.resize(tensor, [342], antialias=True)
    tensor = torchvision.transforms.functional.center_crop(tensor, [299])
    tensor = tensor.float() / 255.0
    tensor = torchvision.transforms.functional.normalize(tensor, [0.485, 0.456, 0.406], [0.229, 0.224, 0.225])
    with torch.no_grad():
        expected = torch.softmax(reference(tensor[None]), dim=1)[0, list(COLD_OBJECTS.values())]
    np.testing.assert_allclose(random_recognizer([image])[0], expected.numpy(), **NETWORK_TOLERANCE)


def test_image_kinds(random_recognizer):
    from PIL import Image

    rgb = random_images(1, seed=11)[0]
    out = random_recognizer([rgb, Image.fromarray(rgb), np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])])
    np.testing.assert_allclose(out[1], out[0], **NETWORK_TOLERANCE)
    np.testing.assert_allclose(out[2], out[0], **NETWORK_TOLERANCE)
    gray = rgb[:, :, 0]
    out = random_recognizer([gray, Image.fromarray(gray), np.repeat(gray[:, :, None], 3, axis=2)])
    np.testing.assert_allclose(out[0], out[2], **NETWORK_TOLERANCE)
    np.testing.assert_allclose(out[1], out[2], **NETWORK_TOLERANCE)
    assert random_recognizer(np.stack(random_images(2))).shape == (2, 18)  # (N, H, W, 3) array


@pytest.mark.parametrize("images, message", [
    ([np.zeros((8, 8, 3), np.float32)], r"image 0: expected uint8 pixels"),
    ([np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8, 2), np.uint8)], r"image 1: expected an \(H, W, 3\)"),
    ([np.zeros((0, 8, 3), np.uint8)], r"image 0: empty image"),
    (np.zeros((8, 8, 3), np.uint8), r"for a single image pass \[image\]"),
])
def test_bad_images(random_recognizer, images, message):
    with pytest.raises(InputError, match=message):
        random_recognizer(images)


def test_recognize_frames(random_recognizer):
    images = random_images(3, seed=5)
    frames = [Frame(float(i), np.array([i, 0.0]), image=im, origin=f"f{i}") for i, im in enumerate(images)]
    frames.insert(1, Frame(9.0, np.zeros(2), objects=np.full(18, 0.5)))  # already known: passes through
    out = list(recognize_frames(frames, random_recognizer, batch_size=2))
    assert [f.timestamp for f in out] == [0.0, 9.0, 1.0, 2.0]
    np.testing.assert_allclose(np.stack([out[0].objects, out[2].objects, out[3].objects]),
                               random_recognizer(images), **NETWORK_TOLERANCE)
    assert out[0].image is None and out[1].objects[0] == 0.5
    with pytest.raises(InputError, match="neither an image nor objects"):
        list(recognize_frames([Frame(0.0, np.zeros(2))], random_recognizer))


# --------------------------------------------------------------------------- weights files


def test_state_dict_without_aux_branch_and_dataparallel_prefix(tmp_path, random_recognizer):
    model = calibrated_inception(0)
    state = {f"module.{k}": v for k, v in model.state_dict().items() if not k.startswith("AuxLogits.")}
    path = tmp_path / "no_aux.pt"
    torch.save(state, path)
    recognizer = ImageNetRecognizer(weights=path)
    images = random_images(1, seed=2)
    np.testing.assert_allclose(recognizer(images), random_recognizer(images), **NETWORK_TOLERANCE)


def test_missing_corrupt_and_truncated_weights(tmp_path, random_weights):
    with pytest.raises(ModelFileError, match=r"nothing\.pt: weights file not found"):
        ImageNetRecognizer(weights=tmp_path / "nothing.pt")
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"this is not a torch file" * 100)
    with pytest.raises(ModelFileError, match=r"garbage\.pt: not a readable PyTorch weights file"):
        ImageNetRecognizer(weights=garbage)
    truncated = tmp_path / "truncated.pt"
    with open(random_weights, "rb") as src:
        truncated.write_bytes(src.read(2_000_000))
    with pytest.raises(ModelFileError, match=r"truncated\.pt: not a readable PyTorch weights file.*truncated or corrupt"):
        ImageNetRecognizer(weights=truncated)
    assert issubclass(ModelFileError, InputError)


def test_weights_that_do_not_fit(tmp_path):
    other = tmp_path / "other.pt"
    torch.save({"layer.weight": torch.zeros(3, 3)}, other)
    with pytest.raises(ModelFileError, match=r"other\.pt: weights do not fit model inception_v3: parameters .* missing"):
        ImageNetRecognizer(weights=other)
    state = inception(0).state_dict()
    state["fc.weight"] = torch.zeros(10, 2048)
    state["fc.bias"] = torch.zeros(10)
    ten_classes = tmp_path / "ten.pt"
    torch.save(state, ten_classes)
    with pytest.raises(ModelFileError, match=r"(?s)ten\.pt: weights do not fit model inception_v3.*size mismatch"):
        ImageNetRecognizer(weights=ten_classes)
    not_a_state = tmp_path / "list.pt"
    torch.save([1, 2, 3], not_a_state)
    with pytest.raises(ModelFileError, match=r"list\.pt: not a model state_dict"):
        ImageNetRecognizer(weights=not_a_state)


def test_default_weights_without_internet_say_what_to_do(monkeypatch):
    def offline(url, *args, **kwargs):
        raise urllib.error.URLError("no route to host")

    monkeypatch.setattr(torchvision.models._api, "load_state_dict_from_url", offline)
    with pytest.raises(InputError, match=r"inception_v3_google-0cc3c7bd\.pth.*--weights FILE"):
        ImageNetRecognizer()
    with pytest.raises(InputError, match=r"ResNet18_Weights\.IMAGENET1K_V1.*--weights FILE"):
        ImageNetRecognizer(model="resnet18", weights="IMAGENET1K_V1")


def test_other_torchvision_model_from_a_file(tmp_path):
    torch.manual_seed(0)
    path = tmp_path / "resnet18.pt"
    torch.save(torchvision.models.resnet18(weights=None).state_dict(), path)
    recognizer = ImageNetRecognizer(model="resnet18", objects=["toaster", "stove"], weights=path)
    out = recognizer(random_images(2))
    assert out.shape == (2, 2) and np.all((out >= 0) & (out <= 1))


def test_argument_errors(random_weights):
    with pytest.raises(InputError, match=r"unknown torchvision classification model 'inception_v4'"):
        ImageNetRecognizer(model="inception_v4")
    with pytest.raises(InputError, match="batch_size must be a positive integer"):
        ImageNetRecognizer(weights=random_weights, batch_size=0)
    with pytest.raises(InputError, match="not a torch device"):
        ImageNetRecognizer(weights=random_weights, device="toaster")
    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="CUDA is not available"):
            ImageNetRecognizer(weights=random_weights, device="cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_gpu_matches_cpu(random_weights, random_recognizer):
    gpu = ImageNetRecognizer(weights=random_weights, device="cuda")
    images = random_images(2)
    np.testing.assert_allclose(gpu(images), random_recognizer(images), rtol=1e-3, atol=1e-7)


def test_semmap_does_not_import_torch():
    code = ("import sys, semmap, semmap.recognition, semmap.io.sources; "
            "assert 'torch' not in sys.modules and 'torchvision' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
