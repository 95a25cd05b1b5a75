"""``surrogate foxglove``: the live bus in Foxglove over its WebSocket protocol (foxglove-sdk)."""
