"""The pipeline against a robot over the network: planned, not built yet; see docs/architecture.md."""
