"""Check the links of the built site: every local ``href``/``src`` of every page names a file
of the build, and every ``#anchor`` an element id of its page. External links are listed, not
fetched (CI machines need not reach the internet). Exit code 1, with each broken link, if any.

Usage: ``python docs/linkcheck.py [docs/_build/html]``
"""

from __future__ import annotations

import html.parser
import os
import sys
import urllib.parse


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag == "a" and "name" in attrs:
            self.ids.add(attrs["name"])
        for key in ("href", "src"):
            if attrs.get(key):
                self.links.append(attrs[key])


def _parse(path: str) -> _Page:
    page = _Page()
    with open(path, encoding="utf-8") as f:
        page.feed(f.read())
    return page


def check(root: str) -> tuple[list[str], int, int]:
    """``(broken, local_links, external_links)`` of the site under ``root``."""
    pages = {}
    for folder, _, files in os.walk(root):
        for name in files:
            if name.endswith(".html"):
                path = os.path.join(folder, name)
                pages[os.path.normpath(path)] = _parse(path)
    broken, local, external = [], 0, 0
    for path, page in pages.items():
        for link in page.links:
            parts = urllib.parse.urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith("mailto:"):
                external += 1
                continue
            local += 1
            target = os.path.normpath(os.path.join(os.path.dirname(path), urllib.parse.unquote(parts.path))) \
                if parts.path else path
            if not os.path.exists(target):
                broken.append(f"{os.path.relpath(path, root)}: {link} (no {os.path.relpath(target, root)})")
                continue
            if parts.fragment and target.endswith(".html"):
                ids = pages[target].ids if target in pages else _parse(target).ids
                if parts.fragment not in ids:
                    broken.append(f"{os.path.relpath(path, root)}: {link} (no #{parts.fragment} there)")
    return broken, local, external


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = argv[0] if argv else os.path.join(os.path.dirname(os.path.abspath(__file__)), "_build", "html")
    if not os.path.isdir(root):
        print(f"linkcheck: no built site at {root} (make docs)", file=sys.stderr)
        return 2
    broken, local, external = check(root)
    for line in broken:
        print(f"broken: {line}")
    print(f"linkcheck: {local} local links, {len(broken)} broken; {external} external links (not fetched)")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
