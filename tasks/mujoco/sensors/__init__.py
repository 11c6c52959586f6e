"""The robots' sensors: range finders (``ranging``), their noise (``noise``), proprioception, wheel slip,
dead reckoning (``odometry``, ``calibration``), communication (``comms``), and the team's suite that reads
them all once per control step (``suite``)."""
