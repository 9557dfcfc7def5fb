"""Test doubles: a kinematic fake robot and simple contact models (no MuJoCo)."""
