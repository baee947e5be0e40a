#!/usr/bin/env python3
"""Checks README.md and docs/*.md against the repository and the built binary.

    python3 .ci/check_docs.py [BINARY]          # BINARY defaults to target/release/muav-validate
    python3 .ci/check_docs.py --paths-only      # without a binary: paths, links, cargo targets

Run from the repository's root. Standard library only.

What is checked:
- every repository path the pages name exists: backticked tokens and markdown link targets
  that look like repository paths (see REPO_PREFIXES and TOP_LEVEL_FILE), after stripping a
  trailing `:line`, `#anchor` or `::item`; a glob (`*`) must match at least one file; `{a,b}`
  is expanded and `<placeholder>` matches anything. Link targets and `../` paths are resolved
  relative to the page, other backticked paths relative to the root. A link to a Markdown
  page's `#anchor` must name one of its headings. Paths a run creates are not checked
  (CREATED_OUTPUT_PREFIXES).
- every command shown in a fenced code block (sh, bash, shell, console or unlabelled) that
  invokes `muav-validate` or `cargo run … -- …`: its subcommand is one `BINARY --help` lists,
  every `--flag` appears in `BINARY [subcommand] --help`, no main-command option comes before
  a subcommand (the binary refuses that), and every file path argument exists (a token with a
  '/', not the value of an output option (OUTPUT_FLAGS), not a shell variable, not a
  placeholder such as K/N or FILE).
- `cargo test … --test NAME` names tests/NAME.rs, `cargo bench … --bench NAME` benches/NAME.rs,
  `cargo run … --example NAME` examples/NAME.rs (in code blocks and in inline code), and any
  other repository path in a shell line (a script, a `VAR=path` value) exists.
- README.md shows the test command CI runs, exactly `cargo test --release`, in a code block.
- README.md is a front door: at most README_MAX_LINES lines, and it links to every docs/*.md
  page (the rest of the documentation lives there, by concept).

Exit 0 with a one-line summary when nothing is wrong, 1 with one `file:line: what` per problem,
2 when the binary is missing or its help cannot be read.
"""

import glob
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

# Paths under these prefixes are written by a run (recordings, campaign results, Slurm shard
# files and logs, example outputs); the pages may name them although a clean checkout has none.
CREATED_OUTPUT_PREFIXES = ("recordings/", "results/", "shards/", "out/")

# A token naming something in the repository starts with one of these ...
REPO_PREFIXES = (
    "src/",
    "tests/",
    "benches/",
    "examples/",
    "experiments/",
    "urdf/",
    "scripts/",
    "docs/",
    ".ci/",
    "recordings/",
)
# ... or is a top-level file such as Cargo.toml or README.md.
TOP_LEVEL_FILE = re.compile(r"^[A-Z][A-Za-z0-9_-]*\.(toml|lock|md|txt|json|ya?ml)$")

# Options whose value is a file or directory the command writes (not checked for existence).
OUTPUT_FLAGS = {"--out", "--csv", "--save"}

# Fenced-block info strings whose lines are shell commands.
SHELL_LANGS = {"", "sh", "bash", "shell", "console", "zsh"}

# Explicitly named exceptions: (page, token) -> reason. Keep this empty or nearly so; every
# entry needs its reason.
ALLOW = {}

DEFAULT_BINARY = "target/release/muav-validate"

# The README is the front door; everything else goes to docs/ by concept.
README_MAX_LINES = 300


class Problems:
    def __init__(self):
        self.items = set()

    def add(self, page, line, what, token=None):
        if token is not None and (page, token) in ALLOW:
            return
        self.items.add((page, line, what))

    def sorted(self):
        return sorted(self.items)


# --------------------------------------------------------------------------------------------
# Markdown parsing


def fenced_blocks_and_text(lines):
    """Splits a page into fenced code blocks [(lang, [(lineno, text)])] and the lines outside
    them [(lineno, text)] (line numbers from 1)."""
    blocks, outside = [], []
    fence = None  # (marker char, length, lang, lines)
    for no, line in enumerate(lines, 1):
        stripped = line.lstrip()
        m = re.match(r"(`{3,}|~{3,})\s*([^`\s]*)", stripped)
        if fence is None:
            if m:
                fence = (m.group(1)[0], len(m.group(1)), m.group(2).lower(), [])
            else:
                outside.append((no, line))
        else:
            closing = re.match(r"(`{3,}|~{3,})\s*$", stripped)
            if closing and closing.group(1)[0] == fence[0] and len(closing.group(1)) >= fence[1]:
                blocks.append((fence[2], fence[3]))
                fence = None
            else:
                fence[3].append((no, line))
    if fence is not None:
        blocks.append((fence[2], fence[3]))
    return blocks, outside


BLOCK_START = re.compile(r"^\s*(#{1,6}\s|\||[-*+]\s|\d+\.\s|>)")


def text_units(outside):
    """Groups the lines outside code blocks into units an inline code span cannot cross:
    paragraphs, single table rows, headings, list items."""
    units, current = [], []
    for no, line in outside:
        if not line.strip():
            if current:
                units.append(current)
            current = []
            continue
        if BLOCK_START.match(line) or line.lstrip().startswith("<!--"):
            if current:
                units.append(current)
            current = [(no, line)]
            if line.lstrip().startswith(("|", "#")):
                units.append(current)
                current = []
            continue
        current.append((no, line))
    if current:
        units.append(current)
    return units


CODE_SPAN = re.compile(r"(?<!`)(`+)(?!`)(.+?)(?<!`)\1(?!`)", re.S)
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_LINK = re.compile(r"^\s*\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")


def spans_and_links(unit):
    """Inline code spans [(lineno, content)] and link targets [(lineno, target)] of a unit."""
    first = unit[0][0]
    text = "\n".join(line for _, line in unit)
    # Line numbers of the unit's lines, by character offset.
    starts, offset = [], 0
    for no, line in unit:
        starts.append((offset, no))
        offset += len(line) + 1

    def line_of(pos):
        found = first
        for off, no in starts:
            if off <= pos:
                found = no
        return found

    spans = [(line_of(m.start()), m.group(2).strip()) for m in CODE_SPAN.finditer(text)]
    no_code = CODE_SPAN.sub(lambda m: " " * len(m.group(0)), text)
    no_code = re.sub(r"<!--.*?-->", lambda m: " " * len(m.group(0)), no_code, flags=re.S)
    links = [(line_of(m.start()), m.group(1)) for m in LINK.finditer(no_code)]
    for i, (no, line) in enumerate(unit):
        m = REF_LINK.match(line)
        if m:
            links.append((no, m.group(1)))
    return spans, links


def heading_anchors(lines):
    """The anchors GitHub gives a page's headings (and explicit <a id/name> anchors)."""
    anchors, seen = set(), {}
    blocks, outside = fenced_blocks_and_text(lines)
    for _, line in outside:
        for m in re.finditer(r"<a\s+(?:id|name)=\"([^\"]+)\"", line):
            anchors.add(m.group(1))
        m = re.match(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        text = m.group(1)
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links: their text
        text = re.sub(r"<[^>]+>", "", text)  # inline HTML
        slug = re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        anchors.add(slug if n == 0 else f"{slug}-{n}")
    return anchors


# --------------------------------------------------------------------------------------------
# Paths


def strip_token(token):
    """A token as a path: surrounding punctuation, `VAR=`, `:line`, `::item`, `#anchor` off."""
    t = token.strip().strip("\"'")
    t = re.sub(r"^[(\[{,;]+", "", t)
    t = re.sub(r"[)\]},;:.!?]+$", "", t) if not t.endswith("/") else t
    m = re.match(r"^[A-Z_][A-Z0-9_]*=(.*)$", t)
    if m:
        t = m.group(1)
    t = t.split("::")[0]
    t = t.split("#")[0]
    t = re.sub(r":\d+(-\d+)?$", "", t)
    return t


def looks_like_repo_path(t):
    return t.startswith(REPO_PREFIXES) or bool(TOP_LEVEL_FILE.match(t))


def is_created_output(rel):
    rel = rel.replace(os.sep, "/")
    return rel.startswith(CREATED_OUTPUT_PREFIXES) or rel.rstrip("/") + "/" in CREATED_OUTPUT_PREFIXES


def expand_braces(t):
    m = re.search(r"\{([^{}]*)\}", t)
    if not m:
        return [t]
    out = []
    for alt in m.group(1).split(","):
        out.extend(expand_braces(t[: m.start()] + alt.strip() + t[m.end() :]))
    return out


def path_exists(root, rel):
    """Whether `rel` (relative to root, possibly with a glob, braces or <placeholders>) names
    something that exists."""
    for alt in expand_braces(rel):
        pattern = re.sub(r"<[^<>]*>", "*", alt)
        full = os.path.normpath(os.path.join(root, pattern))
        want_dir = alt.endswith("/")
        if any(c in pattern for c in "*?["):
            matches = glob.glob(full, recursive=True)
            if want_dir:
                matches = [p for p in matches if os.path.isdir(p)]
            if not matches:
                return False
        elif not (os.path.isdir(full) if want_dir else os.path.exists(full)):
            return False
    return True


def check_path(root, page, line, token, problems, base=None, kind="path"):
    """Checks one path-like token. `base` is the page's directory for relative resolution."""
    t = strip_token(token)
    if not t or "$" in t or t.startswith("/"):
        return False
    if t.startswith(("./", "../")) or base is not None:
        joined = os.path.normpath(os.path.join(base or ".", t))
        rel = os.path.relpath(joined, ".") if not os.path.isabs(joined) else joined
    else:
        rel = t
    rel_posix = rel.replace(os.sep, "/") + ("/" if t.endswith("/") and not rel.endswith("/") else "")
    if rel_posix.startswith("../"):
        problems.add(page, line, f"{kind} `{token}` points outside the repository", token)
        return True
    if is_created_output(rel_posix):
        return True
    if not path_exists(root, rel_posix):
        shown = t if t == rel_posix else f"{t} (= {rel_posix})"
        problems.add(page, line, f"{kind} `{shown}` does not exist", token)
    return True


# --------------------------------------------------------------------------------------------
# The binary's help


class Help:
    def __init__(self, binary):
        self.binary = binary
        self.cache = {}

    def get(self, sub):
        """(subcommands, {flag: takes_value}) of `BINARY [sub] --help`."""
        if sub in self.cache:
            return self.cache[sub]
        args = [self.binary] + ([sub] if sub else []) + ["--help"]
        env = dict(os.environ, NO_COLOR="1", TERM="dumb", COLUMNS="200")
        try:
            done = subprocess.run(args, capture_output=True, text=True, timeout=60, env=env)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise SystemExit(f"check_docs: cannot run `{' '.join(args)}`: {e}") from None
        if done.returncode != 0:
            self.cache[sub] = None
            return None
        subs, flags, section = set(), {"--help": False}, None
        for line in done.stdout.splitlines():
            if re.match(r"^\S.*:\s*$", line):
                section = line.strip().rstrip(":").lower()
                continue
            if section == "commands":
                m = re.match(r"^\s{1,8}([a-z][a-z0-9-]*)(\s|$)", line)
                if m:
                    subs.add(m.group(1))
            m = re.match(r"^\s{1,8}(?:(-[A-Za-z0-9]),\s+)?(--[a-z0-9][a-z0-9-]*)(?:[ =]<[^>]+>)?", line)
            if m:
                takes_value = bool(re.match(r"^\s*(?:-[A-Za-z0-9],\s+)?--[a-z0-9-]+[ =]<", line))
                flags[m.group(2)] = takes_value
                if m.group(1):
                    flags[m.group(1)] = takes_value
            else:
                m = re.match(r"^\s{1,8}(-[A-Za-z0-9])(?:\s|$)", line)
                if m:
                    flags[m.group(1)] = False
        self.cache[sub] = (subs, flags)
        return self.cache[sub]


# --------------------------------------------------------------------------------------------
# Commands in code blocks


def command_lines(lang, block):
    """Shell command lines of a fenced block: [(lineno, text)], continuations joined (a trailing
    backslash, or an indented `[--option …]` line continuing a usage synopsis)."""
    out = []
    for no, line in block:
        text = line.rstrip()
        if lang == "console":
            if not text.lstrip().startswith("$ "):
                continue
            text = text.lstrip()[2:]
        if out and out[-1][1].endswith("\\"):
            out[-1] = (out[-1][0], out[-1][1][:-1] + " " + text.strip())
            continue
        if out and re.match(r"^\s+\[--", text):
            out[-1] = (out[-1][0], out[-1][1] + " " + text.strip())
            continue
        out.append((no, text))
    return out


def split_commands(text):
    """Tokens of a shell line, comments removed, split into commands at ;, &&, || and |."""
    try:
        tokens = shlex.split(text, comments=True)
    except ValueError:
        tokens = re.sub(r"(^|\s)#.*$", "", text).split()
    commands, current = [], []
    for tok in tokens:
        if tok in (";", "&&", "||", "|", "&"):
            if current:
                commands.append(current)
            current = []
        else:
            current.append(tok)
    if current:
        commands.append(current)
    return commands


def is_placeholder(value):
    """K/N, FILE, SHARD.json…, truth|estimate, <x>: a synopsis's placeholder, not a path."""
    return (
        not re.search(r"[a-z]", value)
        or any(c in value for c in "…<>|")
        or "..." in value
    )


def normalize_synopsis_token(tok):
    tok = re.sub(r"^[\[(]+", "", tok)
    return re.sub(r"(\]|…|\.\.\.|\))+$", "", tok)


def check_binary_args(args, page, no, help_, root, problems, counts):
    counts["commands"] += 1
    main = help_.get(None)
    if main is None:
        raise SystemExit(f"check_docs: `{help_.binary} --help` failed")
    subs, main_flags = main
    sub, flags, main_options_seen = None, main_flags, []
    i = 0
    while i < len(args):
        raw = args[i]
        tok = normalize_synopsis_token(raw)
        i += 1
        if not tok:
            continue
        if tok == "--":
            continue
        if tok.startswith("-") and not re.match(r"^-\d", tok):
            name, _, inline_value = tok.partition("=")
            where = f"`muav-validate {sub} --help`" if sub else "`muav-validate --help`"
            if name not in flags:
                problems.add(page, no, f"option `{name}` is not in {where}", name)
                continue
            if sub is None:
                main_options_seen.append(name)
            if flags[name] and not inline_value and i < len(args):
                value = normalize_synopsis_token(args[i])
                i += 1
                if name in OUTPUT_FLAGS or value.startswith("-"):
                    if value.startswith("-"):
                        i -= 1
                    continue
                check_value_path(value, page, no, root, problems)
            elif inline_value and name not in OUTPUT_FLAGS:
                check_value_path(inline_value, page, no, root, problems)
            continue
        if sub is None:
            if tok in subs:
                if main_options_seen:
                    problems.add(
                        page,
                        no,
                        f"main-command option `{main_options_seen[0]}` before the subcommand "
                        f"`{tok}` (the binary refuses it: exit 2)",
                    )
                sub_help = help_.get(tok)
                if sub_help is None:
                    problems.add(page, no, f"`muav-validate {tok} --help` fails", tok)
                    return
                sub, flags = tok, sub_help[1]
                continue
            if not main_options_seen:
                problems.add(page, no, f"`{tok}` is not a subcommand of `muav-validate --help`", tok)
                return
        check_value_path(tok, page, no, root, problems)


def check_value_path(value, page, no, root, problems):
    """A command-line argument that contains '/' and is no placeholder must exist."""
    if "/" not in value or "$" in value or is_placeholder(value):
        return
    v = value.strip("\"'")
    if v.startswith("/") or "://" in v:
        return
    if is_created_output(os.path.normpath(v).replace(os.sep, "/") + ("/" if v.endswith("/") else "")):
        return
    if not path_exists(root, v):
        problems.add(page, no, f"file argument `{v}` does not exist", v)


def cargo_target_checks(tokens, page, no, root, problems, counts):
    """`--test NAME`, `--bench NAME`, `--example NAME` of a cargo command; returns the binary's
    arguments when the command is `cargo run … -- ARGS` of this crate's binary, else None."""
    if len(tokens) < 2 or tokens[0] != "cargo":
        return None
    sub = tokens[1]
    before, after = tokens, None
    if "--" in tokens:
        k = tokens.index("--")
        before, after = tokens[:k], tokens[k + 1 :]
    targets = {"--test": ("tests", "test"), "--bench": ("benches", "bench"), "--example": ("examples", "example")}
    example = False
    for j, tok in enumerate(before):
        name, _, value = tok.partition("=")
        if name in targets and (value or j + 1 < len(before)):
            value = value or before[j + 1]
            folder, what = targets[name]
            counts["cargo"] += 1
            if not (Path(root, folder, value + ".rs").is_file() or Path(root, folder, value, "main.rs").is_file()):
                problems.add(page, no, f"`cargo {sub} {name} {value}`: no {folder}/{value}.rs", value)
            if name == "--example":
                example = True
        if name == "--bin" and (value or (before[j + 1] if j + 1 < len(before) else "")) != "muav-validate":
            example = True
    if sub == "run" and not example and after is not None:
        return after
    return None


def check_shell_block(lang, block, page, root, help_, problems, counts):
    for no, text in command_lines(lang, block):
        for tokens in split_commands(text):
            # Environment assignments, then the command word.
            k = 0
            while k < len(tokens) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", tokens[k]):
                k += 1
            env, cmd = tokens[:k], tokens[k:]
            for tok in env:
                value = tok.split("=", 1)[1]
                if looks_like_repo_path(strip_token(value)):
                    counts["paths"] += 1
                    check_path(root, page, no, value, problems, kind="path")
            if not cmd:
                continue
            word = cmd[0]
            binary_args = None
            if os.path.basename(word) == "muav-validate":
                binary_args = cmd[1:]
            elif word == "cargo":
                binary_args = cargo_target_checks(cmd, page, no, root, problems, counts)
            if binary_args is not None:
                if help_ is not None:
                    check_binary_args(binary_args, page, no, help_, root, problems, counts)
                else:  # --paths-only: the file arguments still
                    previous = None
                    for tok in binary_args:
                        value = normalize_synopsis_token(tok)
                        if previous not in OUTPUT_FLAGS and not value.startswith("-"):
                            check_value_path(value, page, no, root, problems)
                        previous = value.partition("=")[0]
                continue
            # Any other repository path on the line (a script, a data file) must exist.
            for tok in cmd:
                if is_placeholder(tok):
                    continue
                t = strip_token(normalize_synopsis_token(tok))
                if looks_like_repo_path(t):
                    counts["paths"] += 1
                    check_path(root, page, no, t, problems)


def check_inline_cargo(span, page, no, root, problems, counts):
    for tokens in split_commands(span):
        k = 0
        while k < len(tokens) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", tokens[k]):
            k += 1
        cargo_target_checks(tokens[k:], page, no, root, problems, counts)


# --------------------------------------------------------------------------------------------


def check_page(page, root, help_, problems, counts, anchors_of):
    path = Path(root, page)
    lines = path.read_text(encoding="utf-8").splitlines()
    base = os.path.dirname(page) or "."
    blocks, outside = fenced_blocks_and_text(lines)
    for lang, block in blocks:
        if lang in SHELL_LANGS:
            check_shell_block(lang, block, page, root, help_, problems, counts)
    for unit in text_units(outside):
        spans, links = spans_and_links(unit)
        for no, span in spans:
            if "cargo " in span:
                check_inline_cargo(span, page, no, root, problems, counts)
            for tok in span.split():
                t = strip_token(tok)
                if t.startswith(("./", "../")):
                    counts["paths"] += 1
                    check_path(root, page, no, t, problems, base=base)
                elif looks_like_repo_path(t):
                    counts["paths"] += 1
                    check_path(root, page, no, t, problems)
        for no, target in links:
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
                continue  # a URL
            counts["links"] += 1
            file_part, _, anchor = target.partition("#")
            if file_part:
                rel = os.path.normpath(os.path.join(base, file_part)).replace(os.sep, "/")
                if rel.startswith("../"):
                    problems.add(page, no, f"link `{target}` points outside the repository", target)
                    continue
                if is_created_output(rel):
                    continue
                if not path_exists(root, rel + ("/" if file_part.endswith("/") else "")):
                    problems.add(page, no, f"link `{target}` (= {rel}) does not exist", target)
                    continue
            else:
                rel = page
            if anchor and rel.endswith(".md") and os.path.isfile(os.path.join(root, rel)):
                if anchor not in anchors_of(rel):
                    problems.add(page, no, f"link `{target}`: no heading `#{anchor}` in {rel}", target)


def readme_link_targets(lines):
    """The repository files README.md's links point to (anchors dropped, root-relative)."""
    _, outside = fenced_blocks_and_text(lines)
    targets = set()
    for unit in text_units(outside):
        for _, target in spans_and_links(unit)[1]:
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
                continue
            file_part = target.partition("#")[0]
            if file_part:
                targets.add(os.path.normpath(file_part).replace(os.sep, "/"))
    return targets


def main(argv):
    paths_only = "--paths-only" in argv
    rest = [a for a in argv if a != "--paths-only"]
    if any(a.startswith("-") for a in rest) or len(rest) > 1:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    root = "."
    if not (Path(root, "README.md").is_file() and Path(root, "Cargo.toml").is_file()):
        print("check_docs: run from the repository's root (README.md and Cargo.toml not found)", file=sys.stderr)
        return 2
    help_ = None
    if not paths_only:
        binary = rest[0] if rest else DEFAULT_BINARY
        if not os.path.isfile(binary) or not os.access(binary, os.X_OK):
            print(
                f"check_docs: binary {binary} not found (build it with `cargo build --release`, "
                "pass its path, or use --paths-only)",
                file=sys.stderr,
            )
            return 2
        help_ = Help(binary)
        if help_.get(None) is None:
            print(f"check_docs: `{binary} --help` failed", file=sys.stderr)
            return 2

    pages = ["README.md"] + sorted(str(p) for p in Path(root, "docs").glob("*.md"))
    pages = [os.path.relpath(p, root).replace(os.sep, "/") for p in pages]
    problems = Problems()
    counts = {"paths": 0, "links": 0, "commands": 0, "cargo": 0}
    anchor_cache = {}

    def anchors_of(rel):
        if rel not in anchor_cache:
            anchor_cache[rel] = heading_anchors(Path(root, rel).read_text(encoding="utf-8").splitlines())
        return anchor_cache[rel]

    for page in pages:
        check_page(page, root, help_, problems, counts, anchors_of)

    # CI runs the README's test command.
    blocks, _ = fenced_blocks_and_text(Path(root, "README.md").read_text(encoding="utf-8").splitlines())
    if not any(
        split_commands(text) and split_commands(text)[0] == ["cargo", "test", "--release"]
        for lang, block in blocks
        if lang in SHELL_LANGS
        for _, text in command_lines(lang, block)
    ):
        problems.add("README.md", 1, "no code block shows the test command CI runs, exactly `cargo test --release`")

    # The README is a front door: short, and linking to every page of docs/.
    readme_lines = Path(root, "README.md").read_text(encoding="utf-8").splitlines()
    if len(readme_lines) > README_MAX_LINES:
        problems.add(
            "README.md",
            len(readme_lines),
            f"README.md has {len(readme_lines)} lines, more than {README_MAX_LINES}: move "
            "the detail to a page of docs/",
        )
    linked = readme_link_targets(readme_lines)
    for page in pages:
        if page.startswith("docs/") and page not in linked:
            problems.add("README.md", 1, f"README.md does not link to {page}")

    found = problems.sorted()
    for page, line, what in found:
        print(f"{page}:{line}: {what}")
    if found:
        print(f"check_docs: {len(found)} problem(s) in {len(pages)} page(s)", file=sys.stderr)
        return 1
    commands = "commands not checked (--paths-only)" if paths_only else f"{counts['commands']} binary commands"
    print(
        f"check_docs: {len(pages)} pages OK: {counts['paths']} paths, {counts['links']} links, "
        f"{commands}, {counts['cargo']} cargo targets"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
