"""Object recognition: images -> certainties in [0, 1] of a fixed list of objects.

:mod:`semmap.recognition.networks` holds the recognizers (an ImageNet classifier, the
published Inception-v3 by default) and :mod:`semmap.recognition.runtimes` what runs
them (torch, or its ONNX export on ONNX Runtime or OpenVINO). torch is imported only
when a recognizer is built.
"""
from .networks import COLD_OBJECTS, ImageNetRecognizer, ObjectRecognizer, recognize_frames

__all__ = ["COLD_OBJECTS", "ObjectRecognizer", "ImageNetRecognizer", "recognize_frames"]
