"""Watch a run live: a Foxglove WebSocket bridge and the report's two browser demos."""
