"""Genetic-algorithm and damped-least-squares joint trajectory planning with curve fitting."""
