"""The cell in Foxglove, live: a Foxglove WebSocket server fed from the bus (read-only)."""
