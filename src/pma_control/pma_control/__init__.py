"""Computed torque and fuzzy torque control with muscle force allocation."""
