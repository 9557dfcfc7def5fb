"""Randomized campaigns, disturbance profiles, reports and plots."""
