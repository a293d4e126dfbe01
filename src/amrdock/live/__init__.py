"""Live view: the running simulation served to Foxglove over WebSocket (foxglove-sdk)."""
