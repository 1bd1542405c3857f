#!/usr/bin/env python3
"""The docs test: every fenced ```sh and ```python block of README.md and of every page under
docs/ is run (CONTRIBUTING.md, "Documentation"). Standard library only.

    python tools/docs_test.py [--irl target/ci/irl] [--python target/py-venv/bin/python]
                              [--pages GLOB]... [--list] [--jobs N] [--timeout 300]
                              [--require-mujoco] [--keep] [FILE.md ...]

- The pages run in order (README.md, then docs/**/*.md sorted), each in a fresh scratch
  directory holding links to the repository's bench/, docs/, examples/, python/ and tools/;
  a page's blocks run in page order. With FILE.md arguments only those pages run; --pages
  GLOB (fnmatch on the path from the repository root, repeatable) keeps a subset.
- `irl` on PATH is --irl's binary, `python` / `python3` is --python's interpreter (its venv's
  bin/ comes next on PATH); `cargo run [--release ...] -- ARGS` runs as `irl ARGS` (any other
  cargo command fails: such blocks are installation and take a skip directive).
- An `sh` block runs as one `bash -euo pipefail` script; the `python` blocks of a page share
  one namespace (one interpreter per page, like a notebook's kernel). A failure reports the
  page, the block's line and its output (bash: the failing line of the page; Python: the
  traceback, with the page's line numbers). The rest of that page is then not run.
- Directives, in HTML comments on the line(s) just before the fence:
      <!-- docs-test: replace "A" "B"; "C" "D" -->   literal replacements (each A must occur)
      <!-- docs-test: mujoco -->                     needs irl built with `--features mujoco`
      <!-- docs-test: skip: REASON -->               not run; printed with its reason
  Several directives: one comment per line, on consecutive lines before the fence.
- Every fence is classified: an untagged fence, `bash`/`py`-style tags (which would silently not
  run), an unknown or misplaced directive, or an unclosed fence fails the test. Other tags
  (text, toml, json, console...) are not run.
- A MuJoCo block runs when the irl binary has the feature (asked of `irl simulate`), and is
  reported as not run otherwise; with --require-mujoco a binary without it fails the test.

Ends with "N blocks run, K skipped (reasons), F failed"; exit 1 if anything failed, 2 on bad
usage. --list prints every block and what would happen to it, and runs nothing.
"""
import argparse
import concurrent.futures
import dataclasses
import fnmatch
import json
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINKS = ("bench", "docs", "examples", "python", "tools")
RUN_LANGS = ("sh", "python")
# Tags that look like commands but would not be run: refused, so that nothing is untested by
# a typo. (`console` and `pycon`, a session with its output, stay legitimate unrun tags.)
ALIASES = {"bash": "sh", "shell": "sh", "zsh": "sh", "py": "python", "python3": "python",
           "py3": "python"}
OUTPUT_TAIL = 60  # lines of a failed block's output that are printed

OPEN_RE = re.compile(r"^(\s*)(`{3,}|~{3,})(.*)$")
DIRECTIVE_RE = re.compile(r"^\s*<!--\s*docs-test:(.*?)-->\s*$")


@dataclasses.dataclass
class Block:
    page: str                    # as printed: the path from the repository root
    line: int                    # 1-based line of the opening fence (0: not a fence)
    lang: str                    # the info string's first word, lower case ('' untagged)
    code: str = ""
    action: str = "norun"        # run | skip | norun | error
    reason: str = ""             # skip's reason, or the error
    mujoco: bool = False
    replace: list = dataclasses.field(default_factory=list)

    @property
    def where(self):
        return f"{self.page}:{self.line}"


# ---------------------------------------------------------------------------------- parsing

def parse_strings(text):
    """`"A" "B"; "C" "D"` (with \\" and \\\\ escapes; `replace` may be repeated after `;`) ->
    [("A", "B"), ("C", "D")]. ValueError on anything else."""
    pairs, cur, i, n = [], [], 0, len(text)
    while True:
        while i < n and text[i].isspace():
            i += 1
        if i == n:
            break
        c = text[i]
        if c == ";":
            if len(cur) != 2:
                raise ValueError("replace takes pairs of quoted strings: \"A\" \"B\"; \"C\" \"D\"")
            pairs.append(tuple(cur))
            cur = []
            i += 1
            if text[i:].lstrip().startswith("replace"):
                i = text.index("replace", i) + len("replace")
            continue
        if c != '"':
            raise ValueError(f"replace: expected a double-quoted string at `{text[i:]}`")
        i += 1
        s = []
        while True:
            if i >= n:
                raise ValueError("replace: unterminated string")
            if text[i] == "\\" and i + 1 < n and text[i + 1] in '"\\':
                s.append(text[i + 1])
                i += 2
            elif text[i] == '"':
                i += 1
                break
            else:
                s.append(text[i])
                i += 1
        if len(cur) == 2:
            raise ValueError("replace: three strings in a row (pairs are separated by `;`)")
        cur.append("".join(s))
    if len(cur) != 2:
        raise ValueError("replace takes pairs of quoted strings: \"A\" \"B\"; \"C\" \"D\"")
    pairs.append(tuple(cur))
    for a, _ in pairs:
        if a == "":
            raise ValueError("replace: the string to replace is empty")
    return pairs


def parse_directive(body):
    """The text between `docs-test:` and `-->` -> ("mujoco", None) | ("skip", REASON) |
    ("replace", [(A, B), ...]). ValueError if it is none of them."""
    body = body.strip()
    if body == "mujoco":
        return "mujoco", None
    if body.startswith("skip"):
        rest = body[len("skip"):].lstrip()
        if not rest.startswith(":") or not rest[1:].strip():
            raise ValueError("skip needs its reason: <!-- docs-test: skip: REASON -->")
        return "skip", rest[1:].strip()
    if re.match(r"replace\b", body):
        return "replace", parse_strings(body[len("replace"):])
    raise ValueError(f"unknown docs-test directive `{body}` (known: replace \"A\" \"B\"; "
                     "mujoco; skip: REASON)")


def fence_lang(info):
    info = info.strip()
    if info.startswith("{"):  # attribute form: ```{.python .extra title="x"}
        m = re.search(r"\.([\w+-]+)", info)
        return m.group(1).lower() if m else ""
    return info.split()[0].lower() if info else ""


def parse_page(text, page):
    """Every fenced block of a page, classified, in order; errors (untagged fence, orphan or
    unknown directive, unclosed fence) are Blocks with action "error"."""
    lines = text.split("\n")
    blocks, pending, i = [], [], 0  # pending: directives [(line, text)] just above

    def orphans():
        for ln, _ in pending:
            blocks.append(Block(page, ln, "-", action="error",
                                reason="docs-test directive not on the line just before a fence"))
        pending.clear()

    while i < len(lines):
        line = lines[i]
        d = DIRECTIVE_RE.match(line)
        if d:
            pending.append((i + 1, d.group(1)))
            i += 1
            continue
        if "docs-test" in line and "<!--" in line:
            orphans()
            blocks.append(Block(page, i + 1, "-", action="error",
                                reason="malformed docs-test comment (one line: "
                                       "<!-- docs-test: DIRECTIVE -->)"))
            i += 1
            continue
        m = OPEN_RE.match(line)
        if not m or (m.group(2)[0] == "`" and "`" in m.group(3)):
            orphans()
            i += 1
            continue
        indent, fence, info = len(m.group(1).expandtabs(4)), m.group(2), m.group(3)
        close = re.compile(r"^\s*" + re.escape(fence[0]) + "{" + str(len(fence)) + r",}\s*$")
        j = i + 1
        while j < len(lines) and not close.match(lines[j]):
            j += 1
        body = [dedent(ln, indent) for ln in lines[i + 1:j]]
        b = Block(page, i + 1, fence_lang(info), "\n".join(body) + ("\n" if body else ""))
        directives, pending[:] = list(pending), []
        if j == len(lines):
            b.action, b.reason = "error", f"unclosed fence: no closing {fence} below it"
        else:
            classify(b, directives)
        blocks.append(b)
        i = j + 1
    orphans()
    return blocks


def dedent(line, indent):
    k = 0
    while k < indent and k < len(line) and line[k] == " ":
        k += 1
    return line[k:]


def classify(b, directives):
    if b.lang == "":
        b.action = "error"
        b.reason = "untagged fence: tag it sh or python (run) or text, toml... (not run)"
        return
    if b.lang in ALIASES:
        b.action = "error"
        b.reason = (f"`{b.lang}` blocks are not run: tag it {ALIASES[b.lang]} (run) or text "
                    "(not run)")
        return
    parsed = []
    for ln, body in directives:
        try:
            parsed.append(parse_directive(body))
        except ValueError as e:
            b.action, b.reason = "error", f"line {ln}: {e}"
            return
    if b.lang not in RUN_LANGS:
        if parsed:
            b.action = "error"
            b.reason = f"docs-test directive on a `{b.lang}` block, which is not run"
        return
    b.action = "run"
    for kind, arg in parsed:
        if kind == "mujoco":
            b.mujoco = True
        elif kind == "replace":
            b.replace.extend(arg)
        elif kind == "skip":
            b.action, b.reason = "skip", arg
    code = b.code
    for a, r in b.replace:
        if a not in code:
            b.action, b.reason = "error", f"replace: {json.dumps(a)} is not in the block"
            return
        code = code.replace(a, r)


def runnable_code(b):
    code = b.code
    for a, r in b.replace:
        code = code.replace(a, r)
    return code


# ---------------------------------------------------------------------------------- running

PY_DRIVER = r'''
import json, os, sys, traceback
ctl, resp = os.fdopen(int(sys.argv[1]), "r"), os.fdopen(int(sys.argv[2]), "w")
ns = {"__name__": "__main__", "__builtins__": __builtins__}
sys.argv = ["docs-test"]
for req in ctl:
    req = json.loads(req)
    sys.stdout.flush(); sys.stderr.flush()
    fd = os.open(req["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1); os.dup2(fd, 2); os.close(fd)
    ok = True
    try:
        # blank lines first, so that tracebacks give the page's line numbers
        exec(compile("\n" * req["first"] + req["code"], req["file"], "exec"), ns)
    except SystemExit as e:
        if e.code not in (None, 0):
            ok = False
            print(f"SystemExit: {e.code}", file=sys.stderr)
    except BaseException as e:
        ok = False
        tb = e.__traceback__.tb_next if not isinstance(e, SyntaxError) else None
        traceback.print_exception(type(e), e, tb)
    sys.stdout.flush(); sys.stderr.flush()
    resp.write("ok\n" if ok else "fail\n"); resp.flush()
'''

SH_PRELUDE = ("set -E; trap 'rc=$?; echo \"docs-test: {page}:$((LINENO + {off})): exit $rc: "
              "$BASH_COMMAND\" >&2' ERR\n")

CARGO_SHIM = r'''#!/usr/bin/env bash
# docs-test: `cargo run [--release ...] -- ARGS` is `irl ARGS`; other cargo commands are refused.
if [ "${1:-}" = run ]; then
    shift
    while [ $# -gt 0 ] && [ "$1" != -- ]; do shift; done
    [ $# -gt 0 ] && shift
    exec irl "$@"
fi
echo "docs-test: only \`cargo run --release -- ...\` is run (as irl); mark other cargo commands" \
     "<!-- docs-test: skip: REASON -->" >&2
exit 2
'''


def make_bin(root, irl, python):
    bindir = os.path.join(root, "bin")
    os.makedirs(bindir)
    os.symlink(irl, os.path.join(bindir, "irl"))
    for name in ("python", "python3"):  # a wrapper, not a link: a venv is found from its path
        write_exe(os.path.join(bindir, name), f'#!/bin/sh\nexec "{python}" "$@"\n')
    write_exe(os.path.join(bindir, "cargo"), CARGO_SHIM)
    return bindir


def write_exe(path, text):
    with open(path, "w") as f:
        f.write(text)
    os.chmod(path, 0o755)


def has_mujoco(irl):
    """True when the irl binary has the MuJoCo tasks: `irl simulate` lists the environments it
    knows when asked for an unknown one (--help lists them whatever the build)."""
    try:
        p = subprocess.run([irl, "simulate", "--env", "docs-test/none", "--state", "x.npy",
                            "--actions", "x.npy", "--out", "x.npz"], capture_output=True,
                           text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    m = re.search(r"known:([^)]*)\)", p.stderr)
    return bool(m and re.search(r"\bHopper-v5\b", m.group(1)))


def kill_group(pid):
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def tail(path, n=OUTPUT_TAIL):
    try:
        with open(path, errors="replace") as f:
            lines = f.read().rstrip("\n").split("\n")
    except FileNotFoundError:
        return ""
    cut = len(lines) - n
    if cut > 0:
        lines = [f"... ({cut} lines above)"] + lines[-n:]
    return "\n".join(lines)


class PythonSession:
    """One interpreter per page: blocks sent over a pipe, exec'd in one namespace."""

    def __init__(self, python, cwd, env):
        c_r, self.c_w = os.pipe()
        self.r_r, r_w = os.pipe()
        self.p = subprocess.Popen([python, "-c", PY_DRIVER, str(c_r), str(r_w)],
                                  pass_fds=(c_r, r_w), cwd=cwd, env=env,
                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        os.close(c_r)
        os.close(r_w)
        self.buf = b""

    def run(self, b, code, log, timeout):
        """-> (ok, message)"""
        req = json.dumps({"code": code, "first": b.line, "log": log,
                          "file": os.path.join(REPO, b.page) if not os.path.isabs(b.page)
                          else b.page})
        try:
            os.write(self.c_w, (req + "\n").encode())
        except BrokenPipeError:
            return False, f"python exited (code {self.p.wait()}) before this block"
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.r_r], [], [], left)[0]:
                self.close(kill=True)
                return False, f"timed out after {timeout:g} s"
            chunk = os.read(self.r_r, 64)
            if not chunk:
                return False, f"python exited (code {self.p.wait()}) during this block"
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return line == b"ok", ""

    def close(self, kill=False):
        """Ends the interpreter (EOF on its pipe), and what it left running."""
        for fd in (self.c_w, self.r_r):
            try:
                os.close(fd)
            except OSError:
                pass
        if not kill:
            try:
                self.p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        kill_group(self.p.pid)
        self.p.wait()


def run_sh(b, code, meta, cwd, env, log, timeout):
    script = os.path.join(meta, f"block-{b.line}.sh")
    with open(script, "w") as f:  # the prelude is one line: the page's line is LINENO + line - 1
        f.write(SH_PRELUDE.format(page=b.page, off=b.line - 1) + code)
    with open(log, "wb") as out:
        p = subprocess.Popen(["bash", "-euo", "pipefail", script], cwd=cwd, env=env,
                             stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                             start_new_session=True)
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_group(p.pid)
            p.wait()
            return False, f"timed out after {timeout:g} s"
        kill_group(p.pid)  # what the block left running in the background
    return rc == 0, "" if rc == 0 else f"exit {rc}"


@dataclasses.dataclass
class Result:
    page: str
    lines: list
    run: int = 0
    failed: int = 0
    skipped: list = dataclasses.field(default_factory=list)  # reasons


def run_page(index, page, blocks, ctx, emit):
    res = Result(page, [])

    def say(text):
        res.lines.append(text)
        emit(text)

    t_page = time.monotonic()
    slug = re.sub(r"[^A-Za-z0-9]+", "-", page).strip("-")
    base = os.path.join(ctx.root, f"{index:03d}-{slug}")
    work, meta = base, base + ".meta"
    os.makedirs(work)
    os.makedirs(meta)
    for name in LINKS:
        if os.path.exists(os.path.join(REPO, name)):
            os.symlink(os.path.join(REPO, name), os.path.join(work, name))
    session, stopped = None, None
    try:
        for b in blocks:
            if b.action == "norun":
                continue
            if b.action == "error":
                res.failed += 1
                say(f"FAIL  {b.where} {b.lang or '(untagged)'}: {b.reason}")
                continue
            if b.action == "skip":
                res.skipped.append(b.reason)
                say(f"skip  {b.where} {b.lang}: {b.reason}")
                continue
            if stopped:
                res.skipped.append("an earlier block of the page failed")
                say(f"skip  {b.where} {b.lang}: not run, {stopped} failed")
                continue
            if b.mujoco and not ctx.mujoco:
                if ctx.require_mujoco:
                    res.failed += 1
                    say(f"FAIL  {b.where} {b.lang}: needs the mujoco feature, which "
                        f"{ctx.irl} lacks (--require-mujoco)")
                else:
                    res.skipped.append("needs irl built with --features mujoco")
                    say(f"skip  {b.where} {b.lang}: not run, needs irl built with "
                        "--features mujoco")
                continue
            code = runnable_code(b)
            log = os.path.join(meta, f"block-{b.line}.log")
            t0 = time.monotonic()
            if b.lang == "sh":
                ok, msg = run_sh(b, code, meta, work, ctx.env, log, ctx.timeout)
            else:
                if session is None:
                    session = PythonSession(ctx.python, work, ctx.env)
                ok, msg = session.run(b, code, log, ctx.timeout)
                if not ok and msg.startswith("timed out"):
                    session = None
            dt = time.monotonic() - t0
            res.run += 1
            if ok:
                say(f"ok    {b.where} {b.lang} ({dt:.1f} s)")
            else:
                res.failed += 1
                stopped = b.where
                out = tail(log)
                say(f"FAIL  {b.where} {b.lang} ({dt:.1f} s){': ' + msg if msg else ''}"
                    + "".join(f"\n      | {ln}" for ln in out.split("\n") if out))
    finally:
        if session is not None:
            session.close()
    if any(b.action != "norun" for b in blocks):
        say(f"page  {page}: {res.run} run, {len(res.skipped)} skipped, {res.failed} failed "
            f"({time.monotonic() - t_page:.1f} s)")
    return res


# ---------------------------------------------------------------------------------- the CLI

def default_pages():
    pages = ["README.md"] if os.path.exists(os.path.join(REPO, "README.md")) else []
    docs = os.path.join(REPO, "docs")
    found = []
    for d, dirs, files in os.walk(docs):
        dirs.sort()
        found += [os.path.relpath(os.path.join(d, f), REPO) for f in files if f.endswith(".md")]
    return pages + sorted(found)


def page_name(path):
    """The printed name: the path from the repository root when inside it."""
    a = os.path.abspath(path)
    return os.path.relpath(a, REPO) if a.startswith(REPO + os.sep) else a


def describe(b, mujoco, require_mujoco=False):
    if b.action == "norun":
        return f"not run ({b.lang})"
    if b.action == "error":
        return f"FAIL: {b.reason}"
    if b.action == "skip":
        return f"skip: {b.reason}"
    what = "run"
    if b.mujoco:
        what = {True: "run (mujoco)", False: "not run: needs irl built with --features mujoco",
                None: "run if irl has the mujoco feature"}[mujoco]
        if mujoco is False and require_mujoco:
            what = "FAIL: needs irl built with --features mujoco (--require-mujoco)"
    if b.replace:
        what += " with " + "; ".join(f"{json.dumps(a)} -> {json.dumps(r)}" for a, r in b.replace)
    return what


def summary(run, skipped, failed):
    reasons = {}
    for r in skipped:
        reasons[r] = reasons.get(r, 0) + 1
    why = "; ".join(f"{r}: {n}" if n > 1 else r for r, n in reasons.items())
    return (f"{run} blocks run, {len(skipped)} skipped" + (f" ({why})" if why else "")
            + f", {failed} failed")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*", metavar="FILE.md",
                    help="pages to run instead of README.md and docs/**/*.md")
    ap.add_argument("--irl", default=os.path.join(REPO, "target/ci/irl"),
                    help="the irl binary on PATH (default: target/ci/irl)")
    ap.add_argument("--python", default=os.path.join(REPO, "target/py-venv/bin/python"),
                    help="the python on PATH (default: target/py-venv/bin/python)")
    ap.add_argument("--pages", action="append", metavar="GLOB",
                    help="only the pages whose path from the repository root matches (repeatable)")
    ap.add_argument("--list", action="store_true", help="print the blocks and what would run")
    ap.add_argument("--jobs", type=int, default=1, help="pages run in parallel (default 1)")
    ap.add_argument("--timeout", type=float, default=300, help="seconds per block (default 300)")
    ap.add_argument("--require-mujoco", action="store_true",
                    help="a binary without the mujoco feature fails the mujoco blocks")
    ap.add_argument("--keep", action="store_true", help="keep the scratch directories")
    args = ap.parse_args(argv)
    if args.jobs < 1 or args.timeout <= 0:
        ap.error("--jobs and --timeout must be positive")

    paths = args.files or [os.path.join(REPO, p) for p in default_pages()]
    pages = []
    for path in paths:
        name = page_name(path)
        if args.pages and not any(fnmatch.fnmatch(name, g) for g in args.pages):
            continue
        try:
            with open(path, encoding="utf-8") as f:
                pages.append((name, parse_page(f.read(), name)))
        except (OSError, UnicodeDecodeError) as e:
            print(f"docs_test: {path}: {e}", file=sys.stderr)
            return 2
    if not pages:
        print("docs_test: no page matches", file=sys.stderr)
        return 2

    irl = os.path.abspath(args.irl)
    python = os.path.abspath(args.python)
    need_mujoco = any(b.mujoco and b.action == "run" for _, bs in pages for b in bs)
    if args.list:
        mujoco = has_mujoco(irl) if need_mujoco and os.access(irl, os.X_OK) else None
        n = {"run": 0, "skip": 0, "error": 0}
        for name, blocks in pages:
            if not blocks:
                print(f"{name:<40} (no code blocks)")
            for b in blocks:
                print(f"{b.where:<40} {b.lang or '(untagged)':<10} "
                      f"{describe(b, mujoco, args.require_mujoco)}")
                if b.action == "run" and b.mujoco and mujoco is False:
                    n["error" if args.require_mujoco else "skip"] += 1
                elif b.action in n:
                    n[b.action] += 1
        print(f"{len(pages)} pages: {n['run']} blocks would run, {n['skip']} skipped, "
              f"{n['error']} failed")
        return 1 if n["error"] else 0

    for path, what in ((irl, "--irl"), (python, "--python")):
        if not os.access(path, os.X_OK):
            print(f"docs_test: {what} {path}: not an executable", file=sys.stderr)
            return 2
    ctx = argparse.Namespace(irl=irl, python=python, timeout=args.timeout,
                             require_mujoco=args.require_mujoco,
                             mujoco=has_mujoco(irl) if need_mujoco else False)
    if need_mujoco:
        print(f"docs_test: {irl} {'has' if ctx.mujoco else 'lacks'} the mujoco feature")
    ctx.root = tempfile.mkdtemp(prefix="docs-test-")
    bindir = make_bin(ctx.root, irl, python)
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([bindir, os.path.dirname(python), env.get("PATH", "")])
    env["IRL_BIN"] = irl
    env.setdefault("MPLBACKEND", "Agg")
    ctx.env = env

    lock = threading.Lock()
    if args.jobs == 1:
        def emit(text):
            with lock:
                print(text, flush=True)
    else:
        def emit(text):
            pass
    results = []
    try:
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            futs = [pool.submit(run_page, i, name, blocks, ctx, emit)
                    for i, (name, blocks) in enumerate(pages)]
            for fut in futs:  # page order
                r = fut.result()
                if args.jobs > 1:
                    print("\n".join(r.lines), flush=True)
                results.append(r)
    finally:
        if args.keep:
            print(f"docs_test: scratch directories kept in {ctx.root}")
        else:
            shutil.rmtree(ctx.root, ignore_errors=True)
    run = sum(r.run for r in results)
    failed = sum(r.failed for r in results)
    print(summary(run, [s for r in results for s in r.skipped], failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
