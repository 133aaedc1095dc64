"""MuJoCo simulator of the PMA shoulder rig, interchangeable with the hardware bridge."""
