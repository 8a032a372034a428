"""The documentation stays true to the code: paths, links, command lines and settings.

README.md, CHANGELOG.md and the guide in docs/ are checked without running anything: every
``docs/...md`` path named in code or Markdown exists, every relative link resolves (files
and #anchors, by GitHub's heading slugs), every ``footdrake ...`` line in a fenced code block
parses with the command's own argparse parser, and docs/configuration.md names every
setting of SimConfig and TrainConfig, with its default, and no other.
"""

import dataclasses
import re
import shlex
from pathlib import Path

import pytest

from footdrake.cli import build_parser
from footdrake.learning.model import TrainConfig
from footdrake.sim.config import SimConfig

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MARKDOWN = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted(DOCS.glob("*.md"))]
CODE = [*sorted((ROOT / "footdrake").rglob("*.py")), *sorted((ROOT / "examples").glob("*")),
        *sorted((ROOT / "tests").glob("*.py"))]
HISTORY_FILES = {"CHANGELOG.md", "findings.md"}
"""The two pages that tell what changed (docs/CONVENTIONS.md): every other page describes
the present."""

COMMAND_ALLOW_LIST = {
    "footdrake terrain generate $kind --seed $seed --out held/${kind}_$seed.json",
}
"""Command lines with shell variables argparse cannot take as they stand (a loop's)."""

DOC_PATH = re.compile(r"\bdocs/\w[\w./-]*\.md\b")
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def _text(path):
    return path.read_text(encoding="utf-8")


def _rel(path):
    return path.relative_to(ROOT).as_posix()


def _split_fences(text):
    """(prose lines, code blocks): a block is the list of its lines, fences excluded."""
    prose, blocks, block = [], [], None
    for line in text.splitlines():
        if FENCE.match(line):
            if block is None:
                block = []
            else:
                blocks.append(block)
                block = None
        elif block is None:
            prose.append(line)
        else:
            block.append(line)
    assert block is None, "a code fence is never closed"
    return prose, blocks


def github_slug(heading):
    """The anchor GitHub gives a heading: its text lower-cased, without punctuation but
    hyphens and underscores, spaces turned into hyphens (github-slugger's rule)."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text
    text = text.replace("`", "").strip().lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in " -_")
    return text.replace(" ", "-")


def anchors(path):
    """Every #anchor a Markdown file's headings give, with GitHub's -1, -2 for repeats."""
    prose, _ = _split_fences(_text(path))
    seen, out = {}, set()
    for line in prose:
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = github_slug(m.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_github_slug_follows_githubs_rule():
    assert github_slug("The ladder") == "the-ladder"
    assert github_slug("`footdrake walk`: one run") == "footdrake-walk-one-run"
    assert github_slug("Boxes up to 4 cm (6 cm too)") == "boxes-up-to-4-cm-6-cm-too"
    assert github_slug("Eq. 7 as solved, III.A–E") == "eq-7-as-solved-iiiae"
    assert github_slug("sim_config and [a link](x.md)") == "sim_config-and-a-link"


def test_the_guide_has_its_pages():
    pages = {"robot-and-diagram", "terrains", "demonstrations", "learning", "experiment",
             "policies", "configuration", "results", "performance", "limitations",
             "findings", "CONVENTIONS"}
    missing = sorted(p for p in pages if not (DOCS / f"{p}.md").is_file())
    assert not missing, f"docs/ lacks the guide's pages {missing}"


@pytest.mark.parametrize("path", [*CODE, *MARKDOWN], ids=_rel)
def test_every_docs_path_named_exists(path):
    if path.is_dir() or path.suffix not in {".py", ".md", ".yaml"}:
        return
    missing = sorted({p for p in DOC_PATH.findall(_text(path)) if not (ROOT / p).is_file()})
    assert not missing, f"{_rel(path)} names {missing}, which do not exist"


@pytest.mark.parametrize("path", MARKDOWN, ids=_rel)
def test_every_relative_link_resolves(path):
    prose, _ = _split_fences(_text(path))
    text = "\n".join(re.sub(r"`[^`]*`", "", line) for line in prose)  # code spans: no links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading gives #{anchor}")
    assert not broken, f"{_rel(path)}: broken links {broken}"


def _command_lines(path):
    """Each shell line of the fenced code blocks, backslash continuations joined."""
    _, blocks = _split_fences(_text(path))
    for block in blocks:
        pending = ""
        for line in block:
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            yield (pending + line).strip()
            pending = ""


def _footdrake_commands(line):
    """The argument lists of every ``footdrake`` command on a shell line (after ``&&``,
    ``|`` or ``;`` too); a ``$ `` prompt and ``#`` comments are dropped."""
    line = re.sub(r"^\$\s+", "", line)
    try:
        words = shlex.split(line, comments=True)
    except ValueError:
        return []
    commands, current = [], []
    for w in [*words, ";"]:
        if w in {"&&", "||", "|", ";"} or w.endswith(";"):
            if w.endswith(";") and w != ";":
                current.append(w[:-1])
            if current and current[0] == "footdrake":
                commands.append(current[1:])
            current = []
        else:
            current.append(w)
    return commands


def _all_commands():
    for path in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        for line in _command_lines(path):
            for argv in _footdrake_commands(line):
                if " ".join(["footdrake", *argv]) in COMMAND_ALLOW_LIST:
                    continue
                yield pytest.param(argv, id=f"{_rel(path)}: footdrake {' '.join(argv)}"[:150])


def test_the_documents_show_commands():
    assert sum(1 for _ in _all_commands()) > 40, "the command-line check found almost none"


@pytest.mark.parametrize("argv", _all_commands())
def test_every_documented_command_parses(argv, capsys):
    try:
        build_parser().parse_args(argv)
    except SystemExit as e:  # --help and --version exit 0; a usage error exits 2
        assert e.code == 0, (f"`footdrake {' '.join(argv)}` does not parse: "
                             f"{capsys.readouterr().err.strip()}")


@pytest.mark.parametrize("path", [ROOT / "README.md", *sorted(DOCS.glob("*.md"))], ids=_rel)
def test_every_example_script_named_exists(path):
    scripts = set()
    for line in _command_lines(path):
        scripts.update(re.findall(r"\bpython\s+(examples/[\w./-]+\.py)", line))
    missing = sorted(s for s in scripts if not (ROOT / s).is_file())
    assert not missing, f"{_rel(path)} runs {missing}, which do not exist"


def test_readme_is_short():
    n = len(_text(ROOT / "README.md").splitlines())
    assert n <= 250, f"README.md has {n} lines: detail goes to docs/, history to CHANGELOG.md"


@pytest.mark.parametrize("path", MARKDOWN, ids=_rel)
def test_the_guide_describes_the_present(path):
    if path.name in HISTORY_FILES:
        return
    text = _text(path)
    told = re.findall(r"(?:with|before) the (?:earlier|previous|old) \w+", text)
    assert not told, f"{_rel(path)} tells history ({told[:3]}): it goes to CHANGELOG.md"
    hashes = re.findall(r"commit `[0-9a-f]{7,40}`", text)
    assert not hashes, f"{_rel(path)} names superseded runs' commits {hashes[:3]}"


def _settings(obj, prefix=""):
    """Every setting of a config dataclass, dotted into its sections: {name: default}."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out.update(_settings(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def _yaml_text(value):
    """A default as the page writes it: YAML's true and false, else Python's str()."""
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def _documented_settings(title):
    """{name: default} from the table rows of docs/configuration.md's section ``## title``:
    rows whose first cell is a `name` and second cell a `default`."""
    text = _text(DOCS / "configuration.md")
    sections = re.split(r"^## ", text, flags=re.M)
    body = next((s for s in sections if s.startswith(title)), None)
    assert body is not None, f"docs/configuration.md has no section '## {title}'"
    rows = re.findall(r"^\|\s*`([\w.]+)`\s*\|\s*`([^`]*)`\s*\|", body, flags=re.M)
    names = [n for n, _ in rows]
    assert len(names) == len(set(names)), f"{title}: a setting is listed twice"
    return dict(rows)


@pytest.mark.parametrize("title, config", [("SimConfig", SimConfig()),
                                           ("TrainConfig", TrainConfig())])
def test_configuration_page_lists_every_setting_and_no_other(title, config):
    actual = _settings(config)
    documented = _documented_settings(title)
    missing = sorted(set(actual) - set(documented))
    unknown = sorted(set(documented) - set(actual))
    assert not missing, f"docs/configuration.md, {title}: settings not documented {missing}"
    assert not unknown, f"docs/configuration.md, {title}: names no such setting {unknown}"
    wrong = {n: (documented[n], _yaml_text(v)) for n, v in actual.items()
             if documented[n] != _yaml_text(v)}
    assert not wrong, f"docs/configuration.md, {title}: (documented, actual) defaults {wrong}"


def test_configuration_page_names_only_real_settings_in_its_prose():
    sections = {n.split(".")[0] for n in [*_settings(SimConfig()), *_settings(TrainConfig())]
                if "." in n}
    known = {*_settings(SimConfig()), *_settings(TrainConfig())}
    pattern = r"`((?:" + "|".join(sorted(sections)) + r")\.\w+)`"
    named = set(re.findall(pattern, _text(DOCS / "configuration.md")))
    unknown = sorted(named - known)
    assert not unknown, f"docs/configuration.md names no such setting {unknown}"


def test_each_finding_is_short():
    """docs/findings.md: each idea tried in at most 15 lines (idea, command, result, verdict)."""
    sections = re.split(r"^## ", _text(DOCS / "findings.md"), flags=re.M)[1:]
    long = {s.splitlines()[0]: n for s in sections
            if (n := sum(1 for line in s.splitlines()[1:] if line.strip())) > 15}
    assert sections and not long, f"docs/findings.md: entries longer than 15 lines {long}"
