"""Annotators and reviewers: a name, a role and the SHA-256 of a random token (the token itself is shown
once, by ``aptk annotate user add``, and never stored). Tokens are 192 random bits, so a fast hash is
enough: there is nothing to guess by brute force, unlike a chosen password."""

from __future__ import annotations

import datetime as _dt
import hashlib
import hmac
import secrets
from dataclasses import dataclass

from .store import USER_RE, AnnotateError, Unauthorized, Workspace

ROLES = ("annotator", "reviewer")


@dataclass(frozen=True)
class User:
    name: str
    role: str

    @property
    def can_review(self) -> bool:
        return self.role == "reviewer"


def _hash(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def add_user(ws: Workspace, name: str, role: str = "annotator", *, force: bool = False) -> str:
    """Create (or with ``force`` re-key) a user; returns the new token."""
    if not USER_RE.match(name or ""):
        raise AnnotateError(f"user name {name!r} is not allowed: use 1-32 letters, digits, '.', '_' or '-'")
    if role not in ROLES:
        raise AnnotateError(f"role {role!r} unknown; roles are {', '.join(ROLES)}")
    token = secrets.token_urlsafe(24)
    with ws.lock():
        users = ws.read_state("users.json", {"users": []})
        if any(u["name"] == name for u in users["users"]):
            if not force:
                raise AnnotateError(f"user {name!r} exists in {ws.meta / 'users.json'}; pass --force to give them a new token")
            users["users"] = [u for u in users["users"] if u["name"] != name]
        users["users"].append({
            "name": name, "role": role, "token_sha256": _hash(token),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        })
        ws.write_state("users.json", users)
    return token


def list_users(ws: Workspace) -> list[User]:
    return [User(u["name"], u["role"]) for u in ws.read_state("users.json", {"users": []})["users"]]


def has_users(ws: Workspace) -> bool:
    return bool(list_users(ws))


def authenticate(ws: Workspace, token: str | None) -> User:
    if not token:
        raise Unauthorized("this needs a token: sign in with the token `aptk annotate user add NAME` printed")
    h = _hash(token)
    found = None
    for u in ws.read_state("users.json", {"users": []})["users"]:
        if hmac.compare_digest(u["token_sha256"], h):
            found = User(u["name"], u["role"])
    if found is None:
        raise Unauthorized("unknown token: ask for one with `aptk annotate user add NAME`")
    return found
