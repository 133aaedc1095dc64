"""Hardware bridge: proportional valves through D/A outputs, gyroscope feedback, safety."""
