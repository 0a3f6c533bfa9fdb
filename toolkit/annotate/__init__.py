"""Corpus annotation (web app and CLI operations): planned, not built yet; see docs/architecture.md."""
