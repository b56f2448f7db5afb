"""BlazePose GHUM (full) imported from MediaPipe's ``pose_landmark_full.tflite`` into torch, and its use here.

* :mod:`.layers` - torch layers with TensorFlow/TFLite semantics (asymmetric "SAME" padding, half-pixel
  bilinear resize, fused ReLU6) and the weight layout conversions;
* :mod:`.network` - :class:`~.network.BlazePoseGhum`, the named, trainable encoder + regression network;
* :mod:`.tflite_graph` - build-time reader of the ``.tflite`` flatbuffer (needs the ``tflite`` package);
* :mod:`.convert` - tflite graph -> module weights, and the converted weights file;
* :mod:`.landmarks` - its 33 body landmarks -> our 15 joints, and MediaPipe's crop (ROI) convention.

The weights are Apache-2.0 (the MediaPipe maintainers, google-ai-edge/mediapipe-samples issue 407); they
come from the ``mediapipe==0.10.14`` wheel at build time only (``scripts/import_blazepose.py``).
"""
