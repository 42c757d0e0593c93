"""The page under its own Content-Security-Policy (no inline script but the import map, no eval, only
its own origin), from the bundle and from the modules: it loads, draws, one-clicks and says nothing
is refused; every answer says nosniff."""

from __future__ import annotations

import re
import urllib.request

import pytest


@pytest.mark.parametrize("bundle", [True, False])
def test_the_page_works_under_its_content_security_policy(browser, server, bundle):
    server["app"].config["PAGE_BUNDLE"] = bundle
    with urllib.request.urlopen(server["url"] + "/") as r:
        policy = r.headers["Content-Security-Policy"]
        assert "script-src 'self'" in policy and "unsafe-inline" not in policy and "unsafe-eval" not in policy
        assert r.headers["X-Content-Type-Options"] == "nosniff"
    context = browser.new_context(viewport={"width": 1600, "height": 900})  # the policy enforced
    page = context.new_page()
    problems = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" or "Content Security" in m.text else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    try:
        page.goto(server["url"] + "/")
        page.locator("#pointcount").filter(has_text=re.compile(r"^[1-9][0-9,]* points$")).wait_for(timeout=30000)
        page.locator("#frames ol.frames li").first.wait_for()
        # from the keyboard, as a person does (no script of the test's run in the page)
        page.locator("#objects .count").wait_for()
        assert page.locator("#objects tbody tr").count() == 0
        page.keyboard.press("o")  # propose all: the page's own scripts, its API calls
        page.locator("#objects tbody tr").first.wait_for(timeout=30000)
        assert page.locator("#objects tbody tr").count() > 0
        refused = [p for p in problems if "Content Security Policy" in p or "Refused" in p]
        assert refused == [] and problems == []
    finally:
        context.close()


def test_the_page_opened_with_its_token_works_and_without_it_shows_nothing(page, serve, page_data):
    token = "a-lab-token-for-the-browser-test"
    server = serve(page_data, ACCESS_TOKEN=token)
    response = page.goto(server["url"] + "/")
    assert response.status == 401 and "2000_01_01" not in page.content()
    page.wait_for_load_state("networkidle")  # the refused page's own 401s (its favicon too) come first
    page.errors.clear()
    page.goto(server["url"] + f"/?token={token}")
    assert page.url == server["url"] + "/"  # the token left the address bar
    page.wait_for_function("window.latte && window.latte.viewer.count > 0", timeout=30000)
    page.keyboard.press("o")
    page.wait_for_function("window.latte.editor.boxes.length > 0", timeout=30000)
    page.keyboard.press("Control+s")
    page.wait_for_function("window.latte.editor.revision === 1")
    assert page.errors == []
