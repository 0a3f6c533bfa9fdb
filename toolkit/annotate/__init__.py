"""Corpus annotation: the web app (``aptk annotate serve``) and the operations under it.

``ops``, ``queue``, ``propose``, ``check``, ``agreement``, ``exchange`` and ``retrain`` are plain functions
over a corpus folder (``store.Workspace``); the CLI (``cli``), the HTTP layer (``server``) and the tests
call the same ones. See docs/annotate.md.
"""
