"""Tools that drive the simulated cell for perception: calibration views, contact training data."""
