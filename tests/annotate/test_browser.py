"""The page in a real Chromium (Debian's, driven by Playwright; no browser is downloaded), against the
app on uvicorn on loopback, over a temporary copy of the corpus."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

pytest.importorskip("playwright.sync_api")
from playwright.sync_api import expect  # noqa: E402

from annotate_helpers import REPO, LiveServer, free_port  # noqa: E402

ARTIFACTS = Path(os.environ.get("APTK_TEST_ARTIFACTS", REPO / "build" / "test-artifacts"))


def wait_for(cond, timeout=15.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture()
def page_of(browser):
    contexts = []

    def make(srv, token, viewport=(1280, 820)):
        ctx = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
        contexts.append(ctx)
        page = ctx.new_page()
        page.errors = []
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        # the browser logs refused requests (409, 422) as console errors: those are answers, not page errors
        page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" and not m.text.startswith("Failed to load resource") else None)
        page.goto(srv.url)
        page.fill("#token", token)
        page.press("#token", "Enter")
        page.wait_for_selector("#queue-list li")
        return page

    yield make
    for c in contexts:
        c.close()


def open_item(page, text):
    page.click(f"#queue-list .item:has-text('{text}')")
    page.wait_for_selector("#map g.obj")


def stored(ws, eid):
    p = ws.example_path(eid)
    return json.loads(p.read_text()) if p.is_file() else None


def by_text(queued, text):
    return next(i for i in queued if i["text"] == text)


def test_annotate_from_the_queue_end_to_end(live, page_of, ws, tokens, queued):
    page = page_of(live, tokens["ana"])
    it = by_text(queued, "get the ball")
    open_item(page, "get the ball")
    assert page.inner_text("#ed-id") == it["id"]
    assert page.locator("#phrases li").count() >= 3  # S, VP, NP with their groundings
    page.click("#map g.obj[data-id='ball_1']")  # the far ball first ...
    assert page.inner_text("#ed-btarget") == "ball_1"
    page.click("#map g.obj[data-id='ball_2']")  # ... then the one the words describe (the nearest ball)
    assert page.inner_text("#ed-btarget") == "ball_2"
    page.click("#map g.obj[data-id='box_2']", modifiers=["Shift"], position={"x": 3, "y": 3})  # box_2, not the ball in it: hypothesized
    expect(page.locator("#map g.obj.predicted[data-id='box_2']")).to_have_count(1)
    page.click("#btn-submit")
    assert wait_for(lambda: stored(ws, it["id"]) is not None)
    d = stored(ws, it["id"])
    assert d["groundings"]["0"]["behavior"] == ["retrieve(ball_2)"] and d["origin"]["annotator"] == "ana"
    assert d["context"] == {"world": "kitchen", "predicted": ["box_2"]}
    expect(page.locator("#ed-id")).not_to_have_text(it["id"])  # submit and next
    assert page.errors == []


def test_validation_error_is_shown_and_blocks_submission(live, page_of, ws, tokens, queued):
    page = page_of(live, tokens["ana"])
    it = by_text(queued, "get the ball")
    open_item(page, "get the ball")
    page.click("#map g.obj[data-id='ball_1']")  # not the nearest ball: the builder's rule refuses it
    page.click("#btn-submit")
    err = page.locator("#phrases li[data-path='0'] .err")
    err.wait_for()
    assert "nearest" in err.inner_text()
    assert page.is_disabled("#btn-submit")
    assert "problem" in page.inner_text("#valid-state")
    time.sleep(0.3)
    assert stored(ws, it["id"]) is None
    page.keyboard.press("u")  # undo the target change: valid again, submission goes through
    page.click("#btn-validate")
    expect(page.locator("#valid-state")).to_have_text("valid")
    page.click("#btn-submit")
    assert wait_for(lambda: stored(ws, it["id"]) is not None)


def test_two_annotators_one_example_conflict_view(live, page_of, ws, tokens, queued):
    it = by_text(queued, "go to the crackers box")
    a = page_of(live, tokens["ana"])
    b = page_of(live, tokens["bob"])
    open_item(a, "go to the crackers box")
    open_item(b, "go to the crackers box")
    a.click("#btn-submit")
    assert wait_for(lambda: stored(ws, it["id"]) is not None)
    first = stored(ws, it["id"])
    b.click("#btn-submit")
    b.locator("#conflict").wait_for(state="visible")
    assert "version 1" in b.inner_text("#conflict-msg")
    assert "go to the crackers box" in b.inner_text("#conflict-mine")
    assert "by ana" in b.inner_text("#conflict-theirs")
    assert stored(ws, it["id"]) == first  # nothing overwritten
    b.click("#btn-take-theirs")
    expect(b.locator("#ed-version")).to_have_text("version 1")
    b.click("#btn-submit")
    assert wait_for(lambda: (stored(ws, it["id"]) or {}).get("origin", {}).get("version") == 2)
    assert stored(ws, it["id"])["origin"]["edited_by"] == "bob"
    assert a.errors == [] and b.errors == []


def test_review_and_approve(live, page_of, ws, tokens, queued, grounder):
    from toolkit.annotate import ops
    from toolkit.annotate.propose import propose
    from toolkit.annotate.users import User

    it = by_text(queued, "retrieve the ball inside the box")
    p = propose(grounder, it["text"], it["context"])
    ops.save_example(ws, User("ana", "annotator"), it["id"], {k: p[k] for k in ("text", "tree", "context", "groundings")}, 0)
    page = page_of(live, tokens["rev"])
    page.click("#nav button[data-view='review']")
    page.click(f"#review-list .item[data-id='{it['id']}']")
    page.locator("#btn-approve").wait_for()
    assert "retrieve(ball_1)" in page.inner_text("#review-detail")
    page.click("#btn-approve")
    assert wait_for(lambda: stored(ws, it["id"])["origin"]["status"] == "approved")
    assert stored(ws, it["id"])["origin"]["review"]["by"] == "rev"
    expect(page.locator("#review-list")).not_to_contain_text("retrieve the ball inside the box")


def test_keyboard_only_annotation(ws, tokens, grounder, browser):
    from toolkit.annotate.propose import score
    from toolkit.annotate.queue import add_items

    items = add_items(ws, [("go to the crackers box", None, "k"), ("get the ball", None, "k")], default_context={"world": "kitchen"},
                      double_share=0.0, scorer=lambda t, c: score(grounder, t, c))
    with LiveServer(ws, free_port()) as srv:
        ctx = browser.new_context(viewport={"width": 1280, "height": 820})
        page = ctx.new_page()
        page.goto(srv.url)
        page.keyboard.type(tokens["ana"])  # the token field has focus on load
        page.keyboard.press("Enter")
        page.wait_for_selector("#queue-list .item")
        page.keyboard.press("?")
        assert page.locator("#help").is_visible() and "submit and next" in page.inner_text("#keys-table")
        page.keyboard.press("Tab")  # from the first key field (next item) to the second (submit) ...
        page.keyboard.press("w")  # ... and make "w" submit
        page.keyboard.press("Escape")
        assert not page.locator("#help").is_visible()
        first = page.inner_text("#queue-list .item >> nth=0 >> code")
        page.keyboard.press("n")
        expect(page.locator("#ed-id")).to_have_text(first)
        target = page.inner_text("#ed-btarget")
        page.keyboard.press("]")
        assert page.inner_text("#ed-btarget") != target
        page.keyboard.press("u")
        assert page.inner_text("#ed-btarget") == target
        page.keyboard.press("j")
        assert page.get_attribute("#phrases li.sel", "data-path") != "0"
        assert page.inner_text("#btn-submit") == "Submit & next (w)"  # the shortcut is shown where it acts
        page.keyboard.press("s")  # no longer bound
        time.sleep(0.3)
        assert stored(ws, first) is None
        page.keyboard.press("w")
        assert wait_for(lambda: stored(ws, first) is not None)
        assert stored(ws, first)["origin"]["annotator"] == "ana"
        other = next(i["id"] for i in items if i["id"] != first)
        expect(page.locator("#ed-id")).to_have_text(other)
        ctx.close()


def test_screenshot_of_the_main_page(live, page_of, tokens, queued):
    page = page_of(live, tokens["ana"], viewport=(1280, 760))
    open_item(page, "retrieve the ball inside the box")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = ARTIFACTS / "annotate-main.png"
    page.screenshot(path=str(out))
    assert out.stat().st_size > 10_000
    page.select_option("#ed-world", "")  # no world: perception and annotation only, no behavior chips
    expect(page.locator("#map")).to_contain_text("no world")
    expect(page.locator("#phrases li.sel .chip[data-layer='behavior']")).to_have_count(0)
    expect(page.locator("#phrases li.sel .chip[data-layer='perception']")).to_have_count(2)
    # markup typed into an instruction shows as text, it is never run or rendered
    page.click("#nav button[data-view='queue']")
    page.fill("#add-text", "go to the <b>box</b> <img src=x onerror=alert(1)>")
    page.press("#add-text", "Enter")
    page.wait_for_selector("#queue-list .item:has-text('<b>box</b>')")
    assert page.locator("#queue-list b, #queue-list img").count() == 0
    assert page.errors == []


def test_agreement_page_and_adjudication(ws, tokens, grounder, page_of):
    from toolkit.annotate import ops
    from toolkit.annotate.propose import propose
    from toolkit.annotate.queue import add_items
    from toolkit.annotate.users import User

    it = add_items(ws, [("get the ball", None, "d")], default_context={"world": "kitchen"}, double_share=1.0)[0]
    p = propose(grounder, it["text"], it["context"])
    doc = {k: p[k] for k in ("text", "tree", "context", "groundings")}
    ops.save_example(ws, User("ana", "annotator"), it["id"], doc, 0)
    ops.save_example(ws, User("bob", "annotator"), it["id"], doc, 0)  # bob's own version, same as ana's
    with LiveServer(ws, free_port()) as srv:
        page = page_of(srv, tokens["rev"])
        page.click("#nav button[data-view='agreement']")
        row = page.locator("#agree-table tr[data-layer='behavior']")
        expect(row).to_contain_text("100.0%")
        expect(row).to_contain_text("1.000")
        page.click("#agree-items .item")  # to the side-by-side view of the two versions
        expect(page.locator(".adjudicate .version")).to_have_count(2)
        page.click(".adjudicate .version[data-user='bob'] button")
        expect(page.locator("#ed-id")).to_have_text(it["id"])
        page.click("#btn-submit")
        assert wait_for(lambda: stored(ws, it["id"])["origin"]["version"] == 2)
        o = stored(ws, it["id"])["origin"]
        assert o["annotator"] == "ana" and o["edited_by"] == "rev"
        assert not ws.double_path(it["id"], "rev").exists()  # the adjudication edits the example, not a third version
        assert page.errors == []
