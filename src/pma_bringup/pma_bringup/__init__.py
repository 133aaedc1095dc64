"""Launch files, recorder, and the paper's experiments end to end."""
