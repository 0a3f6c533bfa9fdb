"""The HTTP layer of the annotation tool (Starlette on uvicorn): routes that call ``ops``, ``queue``,
``propose``, ``agreement`` and ``retrain``, plus the guard every request passes.

The guard: ``Host`` must be the bound loopback name (no DNS rebinding); writes must be JSON, carry no
foreign ``Origin`` and no cross-site ``Sec-Fetch-Site`` (so another site cannot post into the corpus);
bodies are bounded; every ``/api`` route but ``/api/health`` needs ``Authorization: Bearer TOKEN``.
Pages get a Content-Security-Policy without inline script, and the page renders every text with
``textContent``, so markup in an instruction stays text.
"""

from __future__ import annotations

import json
import threading
from importlib import resources
from pathlib import Path

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from ..classes import BEHAVIOR_TYPES, CLASS_NAMES, RELATIONS
from ..errors import AptkError
from . import ops
from .agreement import agreement
from .check import validate_doc
from .exchange import export_jsonl
from .propose import Models, corpus_worlds, propose, score, world_map
from .queue import add_items, open_items, rescore
from .retrain import Retrainer
from .store import AnnotateError, Conflict, Index, Invalid, NotFound, Workspace, check_id
from .users import User, authenticate

MAX_BODY = 256 * 1024  # bytes of one request body; a corpus example is a few kilobytes
STATIC = ("index.html", "app.js", "app.css")
TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8"}
CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; connect-src 'self'; "
       "base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
SECURITY_HEADERS = [(b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"no-referrer"),
                    (b"x-frame-options", b"DENY"), (b"content-security-policy", CSP.encode()), (b"cache-control", b"no-store")]


class _TooLarge(Exception):
    pass


def _plain(status: int, msg: str) -> Response:
    return JSONResponse({"error": msg}, status_code=status)


class Guard:
    """Pure ASGI middleware: host, cross-site and content-type checks, a body bound, security headers."""

    def __init__(self, app, *, allowed_hosts: set[str] | None, max_body: int = MAX_BODY) -> None:
        self.app = app
        self.allowed_hosts = allowed_hosts
        self.max_body = max_body

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        h = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = h.get("host", "")
        refusal = None
        if self.allowed_hosts is not None and host not in self.allowed_hosts:
            refusal = (421, f"host {host!r} is not this server's address")
        method = scope["method"]
        if refusal is None and method not in ("GET", "HEAD", "OPTIONS"):
            origin = h.get("origin")
            if origin is not None and origin not in (f"http://{host}", f"https://{host}"):
                refusal = (403, f"cross-site request from {origin!r} refused")
            elif h.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
                refusal = (403, "cross-site request refused")
            elif h.get("content-type", "").split(";")[0].strip().lower() != "application/json":
                refusal = (415, "writes must be JSON (Content-Type: application/json)")
            else:
                try:
                    n = int(h.get("content-length", "0") or 0)
                except ValueError:
                    n = 0
                if n > self.max_body:
                    refusal = (413, f"request body of {n} bytes; at most {self.max_body}")
        started = False

        async def send_h(msg):
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
                msg = {**msg, "headers": list(msg.get("headers", [])) + SECURITY_HEADERS}
            await send(msg)

        if refusal is not None:
            return await _plain(*refusal)(scope, receive, send_h)
        total = 0

        async def receive_bounded():
            nonlocal total
            msg = await receive()
            if msg["type"] == "http.request":
                total += len(msg.get("body", b""))
                if total > self.max_body:
                    raise _TooLarge
            return msg

        try:
            await self.app(scope, receive_bounded, send_h)
        except _TooLarge:
            if not started:
                await _plain(413, f"request body over {self.max_body} bytes")(scope, receive, send_h)


class App:
    """State shared by the routes: the workspace, its index, the models and the retrainer."""

    def __init__(self, ws: Workspace, model_dir: Path | None = None, *, double_share: float = 0.10) -> None:
        from ..nlu.models import DEFAULT_DIR

        self.ws = ws
        self.index = Index(ws)
        self.models = Models(Path(model_dir) if model_dir else DEFAULT_DIR)
        self.double_share = double_share
        self.retrainer = Retrainer(ws, self.index, self.models.model_dir, on_models=self._reloaded)

    def _reloaded(self) -> None:
        g = self.models.reload()
        rescore(self.ws, lambda t, c: score(g, t, c))


def _int(r: Request, name: str, default: int, lo: int, hi: int) -> int:
    raw = r.query_params.get(name)
    if raw is None:
        return default
    try:
        v = int(raw)
    except ValueError:
        raise AnnotateError(f"query parameter {name}={raw!r} is not an integer") from None
    return min(max(v, lo), hi)


def _error(e: Exception) -> JSONResponse:
    if isinstance(e, Invalid):
        return JSONResponse({"error": str(e), "errors": e.errors}, status_code=422)
    if isinstance(e, Conflict):
        return JSONResponse({"error": str(e), "current": e.current}, status_code=409)
    if isinstance(e, AnnotateError):
        return JSONResponse({"error": str(e)}, status_code=e.status)
    return JSONResponse({"error": str(e)}, status_code=400)  # other AptkErrors: bad corpus input, unparseable text


def create_app(ws: Workspace, model_dir: Path | None = None, *, allowed_hosts: set[str] | None = None,
               double_share: float = 0.10, max_body: int = MAX_BODY) -> Starlette:
    st = App(ws, model_dir, double_share=double_share)

    async def body(request: Request) -> dict:
        raw = await request.body()
        try:
            d = json.loads(raw.decode("utf-8") or "null")
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise AnnotateError(f"the request body is not valid JSON: {e}") from None
        if not isinstance(d, dict):
            raise AnnotateError("the request body must be a JSON object")
        return d

    def user_of(request: Request) -> User:
        auth = request.headers.get("authorization", "")
        token = auth[7:].strip() if auth.lower().startswith("bearer ") else None
        return authenticate(ws, token)

    def api(fn, *, auth: bool = True):
        async def endpoint(request: Request):
            try:
                user = await run_in_threadpool(user_of, request) if auth else None
                data = await body(request) if request.method in ("POST", "PUT") else {}
                out = await run_in_threadpool(fn, request, user, data)
            except AptkError as e:
                return _error(e)
            return out if isinstance(out, Response) else JSONResponse(out)
        return endpoint

    def static(request: Request):
        name = request.path_params.get("name", "index.html")
        if name not in STATIC:
            return _plain(404, f"no page {name!r}")
        text = resources.files("toolkit.annotate").joinpath("static", name).read_bytes()
        return Response(text, media_type=TYPES[Path(name).suffix])

    # ---- routes ----------------------------------------------------------------------------------
    def health(_r, _u, _d):
        return {"ok": True}

    def me(_r, u: User, _d):
        return {"name": u.name, "role": u.role}

    def config(_r, _u, _d):
        return {"worlds": corpus_worlds(), "classes": list(CLASS_NAMES), "relations": list(RELATIONS),
                "behaviors": list(BEHAVIOR_TYPES), "models": st.models.version, "double_share": st.double_share}

    def queue_list(r: Request, u: User, _d):
        return {"items": open_items(ws, u.name, limit=_int(r, "limit", 200, 1, 10_000))}

    def queue_add(_r, _u, d):
        text = d.get("text")
        ctx = d.get("context") or None
        if ctx is not None:
            world_map(ctx)  # refuses an unknown world before anything is written
        g = st.models.get()
        new = add_items(ws, [(text, ctx, "typed")], default_context={"world": corpus_worlds()[0]} if corpus_worlds() else None,
                        double_share=st.double_share, scorer=lambda t, c: score(g, t, c))
        return {"items": new}

    def examples(r: Request, _u, _d):
        q = r.query_params
        return ops.search(st.index, text=q.get("text", ""), cls=q.get("class", ""), relation=q.get("relation", ""),
                          behavior=q.get("behavior", ""), status=q.get("status", ""), annotator=q.get("annotator", ""),
                          limit=_int(r, "limit", 500, 1, 5000))

    def stats(_r, _u, _d):
        return ops.statistics(st.index)

    def example_get(r: Request, u: User, _d):
        eid = check_id(r.path_params["id"])
        out = ops.open_for_edit(ws, u, eid, r.query_params.get("target"))
        doc, item = out["doc"], out["item"]
        if doc is None:
            out["proposal"] = propose(st.models.get(), item["text"], item["context"])
        else:
            out["proposal"] = propose(st.models.get(), doc["text"], doc.get("context"), doc["tree"])
        return out

    def do_propose(_r, _u, d):
        text, tree, ctx = d.get("text"), d.get("tree"), d.get("context") or None
        if not isinstance(text, (str, type(None))) or not isinstance(tree, (str, type(None))):
            raise AnnotateError("'text' and 'tree' must be strings")
        return propose(st.models.get(), text, ctx, tree)

    def do_validate(_r, _u, d):
        doc = {"schema": "aptk-corpus/1", "origin": {"kind": "annotated"}, **(d.get("example") or {})}
        _e, errors, warnings = validate_doc(doc)
        return {"ok": not errors, "errors": errors, "warnings": warnings}

    def example_put(r: Request, u: User, d):
        eid = check_id(r.path_params["id"])
        saved = ops.save_example(ws, u, eid, d.get("example"), d.get("version"), d.get("target"))
        return {"saved": saved, "version": saved["origin"]["version"]}

    def example_review(r: Request, u: User, d):
        eid = check_id(r.path_params["id"])
        return {"reviewed": ops.review(ws, u, eid, str(d.get("action")), d.get("version"), str(d.get("comment") or ""))}

    def example_versions(r: Request, _u, _d):
        return ops.versions(ws, r.path_params["id"])

    def map_for(_r, _u, d):
        ctx = d.get("context")
        if not isinstance(ctx, dict):
            raise AnnotateError("'context' must be an object such as {\"world\": \"kitchen\"}")
        return world_map(ctx)

    def agree(_r, _u, _d):
        return agreement(ws)

    def retrain_get(_r, _u, _d):
        return st.retrainer.status()

    def retrain_post(_r, u: User, d):
        if not u.can_review:
            raise AnnotateError("retraining needs the reviewer role")
        folds = d.get("folds", 3)
        if not isinstance(folds, int) or not 2 <= folds <= 10:
            raise AnnotateError("'folds' must be an integer from 2 to 10")
        return st.retrainer.start(folds=folds, evaluate=bool(d.get("evaluate", True)))

    def retrain_stop(_r, u: User, _d):
        if not u.can_review:
            raise AnnotateError("stopping a retraining needs the reviewer role")
        return {"stopped": st.retrainer.stop()}

    def export(_r, _u, _d):
        return Response(export_jsonl(st.index), media_type="application/x-ndjson",
                        headers={"content-disposition": "attachment; filename=approved.jsonl"})

    def not_found(_r, _u, _d):
        raise NotFound("no such API route")

    routes = [
        Route("/", static, methods=["GET"]),
        Route("/static/{name}", static, methods=["GET"]),
        Route("/favicon.ico", lambda _r: Response(status_code=204), methods=["GET"]),
        Route("/api/health", api(health, auth=False), methods=["GET"]),
        Route("/api/me", api(me), methods=["GET"]),
        Route("/api/config", api(config), methods=["GET"]),
        Route("/api/queue", api(queue_list), methods=["GET"]),
        Route("/api/queue", api(queue_add), methods=["POST"]),
        Route("/api/examples", api(examples), methods=["GET"]),
        Route("/api/stats", api(stats), methods=["GET"]),
        Route("/api/examples/{id}", api(example_get), methods=["GET"]),
        Route("/api/examples/{id}", api(example_put), methods=["PUT"]),
        Route("/api/examples/{id}/review", api(example_review), methods=["POST"]),
        Route("/api/examples/{id}/versions", api(example_versions), methods=["GET"]),
        Route("/api/propose", api(do_propose), methods=["POST"]),
        Route("/api/validate", api(do_validate), methods=["POST"]),
        Route("/api/map", api(map_for), methods=["POST"]),
        Route("/api/agreement", api(agree), methods=["GET"]),
        Route("/api/retrain", api(retrain_get), methods=["GET"]),
        Route("/api/retrain", api(retrain_post), methods=["POST"]),
        Route("/api/retrain/stop", api(retrain_stop), methods=["POST"]),
        Route("/api/export.jsonl", api(export), methods=["GET"]),
        Route("/api/{rest:path}", api(not_found), methods=["GET", "POST", "PUT", "DELETE"]),
    ]
    app = Starlette(routes=routes)
    app.state.annotate = st
    return Guard(app, allowed_hosts=allowed_hosts, max_body=max_body)  # type: ignore[return-value]


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def allowed_hosts_for(host: str, port: int) -> set[str] | None:
    """Loopback binds accept only loopback Host headers; other binds (tokens required) accept any."""
    if host in LOOPBACK:
        names = ("127.0.0.1", "localhost", "[::1]")
        return {f"{n}:{port}" for n in names} | set(names)
    return None


def check_bind(ws: Workspace, host: str) -> None:
    """Only loopback may be served to a workspace without users (nobody could sign in, anyone could read)."""
    from .users import has_users

    if host not in LOOPBACK and not has_users(ws):
        raise AnnotateError(f"refusing to bind {host}: no users with tokens in {ws.meta / 'users.json'}; "
                            "add one with `aptk annotate user add NAME` (or bind 127.0.0.1)")


def serve(ws: Workspace, *, host: str = "127.0.0.1", port: int = 8765, model_dir: Path | None = None, double_share: float = 0.10) -> None:
    import uvicorn

    check_bind(ws, host)
    app = create_app(ws, model_dir, allowed_hosts=allowed_hosts_for(host, port), double_share=double_share)
    st: App = app.app.state.annotate  # type: ignore[attr-defined]

    def warm() -> None:  # read the corpus and load the models before the first request needs them
        st.index.rows()
        try:
            st.models.get()
        except AptkError:
            pass  # reported on the first proposal

    threading.Thread(target=warm, daemon=True).start()
    uvicorn.run(app, host=host, port=port, log_level="warning", access_log=False)
