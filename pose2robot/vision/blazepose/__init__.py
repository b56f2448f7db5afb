"""BlazePose GHUM (full) imported from MediaPipe's ``pose_landmark_full.tflite`` into torch, and its use here.

* :mod:`.layers` - torch layers with TensorFlow/TFLite semantics (asymmetric "SAME" padding, half-pixel
  bilinear resize, fused ReLU6) and the weight layout conversions;
* :mod:`.network` - :class:`~.network.BlazePoseGhum`, the named, trainable encoder + regression network;
* :mod:`.weights`, :mod:`.detector_weights` - the converted / fine-tuned / shipped weights files -> modules;
* :mod:`.landmarks` - its 33 body landmarks -> our 15 joints, and MediaPipe's crop (ROI) convention.

The weights are Apache-2.0 (the MediaPipe maintainers, google-ai-edge/mediapipe-samples issue 407); they
come from the ``mediapipe==0.10.14`` wheel at build time only (``scripts/import_blazepose.py``; the tflite
reader and the graph -> weights conversion are :mod:`pose2robot.vision.training.blazepose`, with fine-tuning).
"""
