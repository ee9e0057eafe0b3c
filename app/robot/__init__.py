"""Romeo: its description (URDF with eye joints), kinematic model and robot backends."""
