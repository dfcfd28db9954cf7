"""/docs and /redoc work without internet access: every script, style sheet and icon the
pages load is served by this server (from the installed package), none from a CDN."""

import re

import pytest

from services.api import docs_pages


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_the_docs_pages_load_nothing_from_another_host(api, page):
    if docs_pages.assets_dir() is None:
        pytest.fail(f"{docs_pages.ASSET_PACKAGE} is not installed: the docs pages would need a CDN")
    client, _ = api
    r = client.get(page)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    urls = re.findall(r"""(?:src|href)\s*=\s*['"]([^'"]+)['"]""", r.text) + re.findall(r"url:\s*'([^']+)'", r.text)
    assert urls, r.text
    external = [u for u in urls if re.match(r"^(https?:)?//", u)]
    assert not external, f"{page} loads {external}"
    for u in urls:
        got = client.get(u)
        assert got.status_code == 200 and got.content, (page, u, got.status_code)
