"""Robot-side motion: online jerk-limited streaming to the robot (YuMi's PLC, InMoov's / NAO's robot PC),
taught trajectories as time functions (paper 002) and their execution-time optimisation, for every robot
profile (``robots/``). Inputs come from ``sequences/`` (frames, temporal state); outputs go to ``plc/`` or
``robots/link/``. See docs/motion.md."""
