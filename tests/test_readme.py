"""The README and the getting-started page: their Python examples run as written, their links
to the repository's pages lead to files, and the README stays a page a newcomer reads in five
minutes (issue 35: at most 250 lines)."""

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGES = ["README.md", os.path.join("docs", "getting-started.md")]


def blocks(page: str) -> list[str]:
    with open(os.path.join(ROOT, page)) as f:
        return re.findall(r"```python\n(.*?)```", f.read(), re.S)


@pytest.mark.parametrize("page, index", [(p, i) for p in PAGES for i in range(len(blocks(p)))])
def test_the_python_examples_run(page, index):
    exec(compile(blocks(page)[index], f"{page} example {index}", "exec"), {})


def test_the_readme_is_short_and_its_links_lead_somewhere():
    with open(os.path.join(ROOT, "README.md")) as f:
        text = f.read()
    assert len(text.splitlines()) <= 250
    links = re.findall(r"\]\(([^)#\s]+)", text)
    local = [link for link in links if "://" not in link]
    assert local, "the README links its pages"
    for link in local:
        assert os.path.exists(os.path.join(ROOT, link)), link
    assert "Adapting to Robot Malfunctions" in text and "Master Soccer" in text  # the reports, defined once
