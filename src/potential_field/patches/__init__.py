"""Agent-frame image patches cut from scene images."""
