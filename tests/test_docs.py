"""The Markdown files' relative links resolve: every [text](path) in the README and under docs/
names a file or folder that exists, relative to the file that links to it."""

import glob
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def markdown_files():
  return [os.path.join(ROOT, "README.md")] + sorted(
      glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True))


def broken_links(path):
  """The relative link targets in the Markdown file at `path` that do not exist."""
  text = open(path).read()
  text = re.sub(r"```.*?```", "", text, flags=re.S)  # code blocks hold no links
  bad = []
  for target in LINK.findall(text):
    if re.match(r"[a-z]+:", target) or target.startswith("#"):
      continue  # a URL or an anchor in the same file
    file = target.split("#", 1)[0]
    if not os.path.exists(os.path.join(os.path.dirname(path), file)):
      bad.append(target)
  return bad


def test_every_relative_link_in_the_docs_resolves():
  files = markdown_files()
  assert len(files) > 5
  bad = {os.path.relpath(f, ROOT): b for f in files if (b := broken_links(f))}
  assert not bad, bad


def test_a_broken_link_is_found(tmp_path):
  (tmp_path / "there.md").write_text("x")
  page = tmp_path / "page.md"
  page.write_text("[ok](there.md) [anchor](#x) [web](https://example.org) [gone](nothere.md#a)\n"
                  "```\n[in code](ignored.md)\n```\n")
  assert broken_links(str(page)) == ["nothere.md#a"]
