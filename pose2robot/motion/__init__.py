"""Robot-side motion: online jerk-limited streaming to the PLC, taught trajectories as time functions
(paper 002) and their execution-time optimisation. Inputs come from ``sequences/`` (frames, temporal
state); outputs go to ``plc/``. See docs/motion.md."""
