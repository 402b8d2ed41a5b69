"""Experiments over the closed loop: the Monte Carlo campaign."""
