"""BlazePose's training and build-time side (the run-time network is :mod:`pose2robot.vision.blazepose`).

* :mod:`.finetune`, :mod:`.finetune_data`, :mod:`.cli` - ``pose2robot train``: fine-tuning on LSPET (and
  optional renders) from the imported or a fine-tuned checkpoint;
* :mod:`.composite` - two-person composites of LSPET photos for the person-finding evaluations;
* :mod:`.source`, :mod:`.reference` - the ``mediapipe==0.10.14`` wheel the tflite models come from, and the
  LiteRT interpreter the import is checked against (build time only).
"""
