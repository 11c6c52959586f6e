"""Tools that work on the MuJoCo models: rendering their pictures and calibrating them against the real robots."""
