#!/usr/bin/env python3
"""Tests of tools/docs_test.py: its parser (fences, tags, directives, what fails), and one page
run end to end with a stand-in irl. Plain `python tools/test_docs_test.py` (unittest), or pytest."""
import contextlib
import io
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import docs_test as dt  # noqa: E402


def parse(text):
    return dt.parse_page(text, "p.md")


class Fences(unittest.TestCase):
    def test_tags_lines_and_bodies(self):
        blocks = parse("# t\n\n```sh\necho a\n```\n\n~~~~python\nx = 1\n~~~~\n\n```text\nout\n```\n")
        self.assertEqual([(b.line, b.lang, b.action) for b in blocks],
                         [(3, "sh", "run"), (7, "python", "run"), (11, "text", "norun")])
        self.assertEqual(blocks[0].code, "echo a\n")
        self.assertEqual(blocks[1].code, "x = 1\n")

    def test_longer_fence_holds_a_shorter_one(self):
        (b,) = parse("````markdown\n```sh\nnot a block\n```\n````\n")
        self.assertEqual((b.lang, b.action, b.code), ("markdown", "norun", "```sh\nnot a block\n```\n"))

    def test_indented_fence_in_a_list_is_dedented(self):
        (b,) = parse("- item\n\n    ```sh\n    echo a\n      echo b\n    ```\n")
        self.assertEqual((b.line, b.code), (3, "echo a\n  echo b\n"))

    def test_info_string_forms(self):
        blocks = parse('```python title="x.py"\n1\n```\n```{.sh .copy}\n2\n```\n```Python\n3\n```\n')
        self.assertEqual([b.lang for b in blocks], ["python", "sh", "python"])

    def test_inline_backticks_are_not_a_fence(self):
        self.assertEqual(parse("``` `code` ```\n"), [])


class Directives(unittest.TestCase):
    def test_replace_pairs_escapes_and_semicolons(self):
        self.assertEqual(dt.parse_directive(r'replace "--steps 2000000" "--steps 4096"; "a;\"b\"" "c\\d"'),
                         ("replace", [("--steps 2000000", "--steps 4096"), ('a;"b"', "c\\d")]))
        self.assertEqual(dt.parse_directive('replace "a" "b"; replace "c" ""'),
                         ("replace", [("a", "b"), ("c", "")]))

    def test_mujoco_and_skip(self):
        self.assertEqual(dt.parse_directive(" mujoco "), ("mujoco", None))
        self.assertEqual(dt.parse_directive("skip: needs the network"), ("skip", "needs the network"))

    def test_bad_directives(self):
        for body in ("skip", "skip:", "frobnicate", 'replace "a"', 'replace "a" "b" "c"',
                     'replace a b', 'replace "a" "b";', 'replace "" "b"', 'replace "a'):
            with self.assertRaises(ValueError, msg=body):
                dt.parse_directive(body)

    def test_directives_apply_to_the_next_block(self):
        text = ('<!-- docs-test: mujoco -->\n<!-- docs-test: replace "1000" "10" -->\n'
                "```sh\nirl train --steps 1000\n```\n"
                "<!-- docs-test: skip: installation -->\n```sh\npip install .\n```\n")
        a, b = parse(text)
        self.assertEqual((a.action, a.mujoco, a.replace), ("run", True, [("1000", "10")]))
        self.assertEqual(dt.runnable_code(a), "irl train --steps 10\n")
        self.assertEqual((b.action, b.reason), ("skip", "installation"))


class Failures(unittest.TestCase):
    def error(self, text):
        errs = [b for b in parse(text) if b.action == "error"]
        self.assertEqual(len(errs), 1, [b.reason for b in parse(text)])
        return errs[0]

    def test_untagged(self):
        self.assertIn("untagged", self.error("text\n\n```\nx\n```\n").reason)

    def test_alias_tags_would_not_run(self):
        self.assertIn("tag it sh", self.error("```bash\nx\n```\n").reason)
        self.assertIn("tag it python", self.error("```py\nx\n```\n").reason)

    def test_unknown_directive(self):
        e = self.error("<!-- docs-test: frobnicate -->\n```sh\nx\n```\n")
        self.assertEqual(e.line, 2)
        self.assertIn("line 1: unknown docs-test directive", e.reason)

    def test_orphan_and_malformed_directives(self):
        self.assertEqual(self.error("<!-- docs-test: mujoco -->\n\n```sh\nx\n```\n").line, 1)
        self.assertIn("malformed", self.error("<!-- docs-test: mujoco\n```sh\nx\n```\n").reason)

    def test_directive_on_a_block_that_is_not_run(self):
        self.assertIn("not run", self.error("<!-- docs-test: mujoco -->\n```text\nx\n```\n").reason)

    def test_replace_must_match(self):
        self.assertIn("is not in the block",
                      self.error('<!-- docs-test: replace "9" "1" -->\n```sh\nx\n```\n').reason)

    def test_unclosed(self):
        self.assertIn("unclosed", self.error("```sh\nx\n").reason)


FAKE_IRL = """#!/bin/sh
if [ "$1" = simulate ]; then echo "irl: error: --env: unknown environment (known: Pendulum-v1, Hopper-v5)" >&2; exit 2; fi
echo "fake irl $*"
"""

PAGE = """# A page

```sh
test -L bench && test -L tools
irl tour --out x > out.txt
cargo run --release -- learn mce >> out.txt
grep -q 'fake irl tour --out x' out.txt && grep -q 'fake irl learn mce' out.txt
```

```python
n = 41
```

<!-- docs-test: mujoco -->
<!-- docs-test: replace "n += 100" "n += 1" -->
```python
n += 100  # the namespace is the page's; the docs test runs n += 1
assert n == 42 and open("out.txt").read().count("fake irl") == 2, n
```

<!-- docs-test: skip: installation -->
```sh
pip install .
```

```python
import sys
assert sys.executable
raise RuntimeError("line 27, " + str(n))
```

```sh
echo not reached
```
"""


class EndToEnd(unittest.TestCase):
    def test_a_page(self):
        with tempfile.TemporaryDirectory() as d:
            irl, page = os.path.join(d, "irl"), os.path.join(d, "page.md")
            dt.write_exe(irl, FAKE_IRL)
            with open(page, "w") as f:
                f.write(PAGE)
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                rc = dt.main(["--irl", irl, "--python", sys.executable, "--require-mujoco", page])
            out = out.getvalue()
        self.assertEqual(rc, 1, out)
        self.assertIn(f"ok    {page}:3 sh", out)
        self.assertIn(f"ok    {page}:16 python", out)
        self.assertIn(f"skip  {page}:22 sh: installation", out)
        self.assertIn(f"FAIL  {page}:26 python", out)
        self.assertIn(f'File "{page}", line 29', out)  # the page's line in the traceback
        self.assertIn("RuntimeError: line 27, 42", out)
        self.assertIn(f"skip  {page}:32 sh: not run, {page}:26 failed", out)
        self.assertIn("4 blocks run, 2 skipped (installation; an earlier block of the page "
                      "failed), 1 failed", out)


if __name__ == "__main__":
    unittest.main()
