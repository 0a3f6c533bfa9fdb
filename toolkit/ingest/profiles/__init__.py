"""Bundled topic profiles (YAML), loaded by ``toolkit.ingest.profile.load_profile``; a package so wheels ship them."""
