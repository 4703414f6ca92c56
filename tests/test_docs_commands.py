"""The commands and links of README.md and docs/*.md are real.

Every fenced command block (```bash, sh, shell, console, or an unlabelled block whose lines
start with ``python -m had_lightning`` or ``make``) is read line by line (``\\`` continuations
joined, leading ``VAR=value``, ``srun``, ``nice`` and ``$`` prompts skipped):

* ``python -m had_lightning SUB ...`` (also ``had-lightning SUB``, ``torchrun ... -m
  had_lightning SUB``) is parsed by the CLI's own parser (``cli.build_parser``), so the
  subcommand, every option, its choices and its types must be the command's;
* the ``key=value`` overrides of a command that takes them (``fit``, ``test``, ``sweep``,
  ``ship``, ``cooldown``) must name keys of ``ExperimentConfig`` with values of their type
  (``test`` and ``ship``: only the groups an evaluation may change), and ``experiment=NAME``
  a file under ``configs/experiment/``;
* ``python -m had_lightning.MODULE`` must name a module that exists;
* ``make TARGET`` must name a target of the Makefile.

In ```python blocks, every ``from had_lightning... import NAME`` must resolve.

Every relative Markdown link must point to a file that exists and, with ``#anchor``, to a
heading of that file (GitHub's anchors). The checker's own tests feed it bad lines and links.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import shlex
import unicodedata
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
COMMAND_LANGS = {"bash", "sh", "shell", "console", "zsh"}
PREFIXES = ("env", "srun", "nice", "time", "exec", "sudo")


# ---- reading the Markdown ----------------------------------------------------------------

@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the first line inside the fence
    lang: str
    text: str


FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})(?P<info>[^`\n]*)$")


def fenced_blocks(path: Path, text: str) -> list[Block]:
    """Every fenced code block of ``text`` (indented fences inside list items included)."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        lang = m["info"].strip().split(" ")[0].lower() if m["info"].strip() else ""
        body, j = [], i + 1
        while j < len(lines) and not re.match(rf"^[ \t]*{re.escape(fence[0])}{{{len(fence)},}}[ \t]*$", lines[j]):
            body.append(lines[j][indent:] if lines[j][:indent].strip() == "" else lines[j])
            j += 1
        blocks.append(Block(path, i + 2, lang, "\n".join(body)))
        i = j + 1
    return blocks


def is_command_block(block: Block) -> bool:
    if block.lang in COMMAND_LANGS:
        return True
    if block.lang:
        return False
    first = [line.strip() for line in block.text.splitlines() if line.strip() and not line.strip().startswith("#")]
    return bool(first) and all(re.match(r"^(\$ )?(python3? -m had_lightning|had-lightning|make )", s) for s in first[:1])


def command_lines(text: str) -> list[str]:
    """The block's shell lines, continuations joined, prompts and comment lines dropped."""
    out, pending = [], ""
    for raw in text.splitlines():
        line = raw.rstrip()
        if not pending and line.lstrip().startswith("$ "):
            line = line.lstrip()[2:]
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = (pending + line).strip()
        pending = ""
        if line and not line.startswith("#"):
            out.append(line)
    if pending.strip():
        out.append(pending.strip())
    return out


# ---- the CLI's own parser and config -----------------------------------------------------

_PARSER = None


def _parser():
    global _PARSER
    if _PARSER is None:
        from had_lightning.cli import build_parser

        _PARSER = build_parser()
    return _PARSER


def makefile_targets() -> set[str]:
    targets = set()
    for line in (REPO / "Makefile").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+(?:[ \t]+[A-Za-z0-9_.\-]+)*)[ \t]*:(?!=)", line)
        if m:
            targets |= {t for t in m.group(1).split() if not t.startswith(".")}
    return targets


def experiments() -> set[str]:
    return {p.stem for p in (REPO / "configs" / "experiment").glob("*.yaml")}


def check_override(item: str) -> str | None:
    """A problem with one ``key=value`` override, or None."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from had_lightning.config import ExperimentConfig

    if "=" not in item:
        return f"{item!r} is not key=value"
    key, value = item.split("=", 1)
    if key == "experiment":
        return None if value in experiments() else f"no experiment {value!r} (configs/experiment/: {sorted(experiments())})"
    node = OmegaConf.structured(ExperimentConfig)
    for part in key.split("."):
        if not OmegaConf.is_config(node) or part not in node:
            return f"{key!r} is not a config key"
        node = node[part] if not OmegaConf.is_missing(node, part) else None
    if "$" in value or value.startswith("<"):
        return None  # a placeholder: the key is checked, the value is the reader's
    try:
        OmegaConf.merge(OmegaConf.structured(ExperimentConfig), OmegaConf.from_dotlist([item]))
    except OmegaConfBaseException as err:
        return f"{item!r}: {str(err).splitlines()[0]}"
    return None


def _parse(argv: list[str]) -> tuple[object | None, str | None]:
    """argparse's verdict on ``python -m had_lightning ARGV``: (namespace, None) or (None, its error)."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            return _parser().parse_args(argv), None
    except SystemExit as stop:
        if stop.code in (0, None):  # --help, --version
            return None, None
        lines = [s for s in err.getvalue().splitlines() if s.startswith("python -m had_lightning") and "error:" in s]
        return None, (lines[-1] if lines else err.getvalue().strip().splitlines()[-1])


def check_line(line: str) -> list[str]:
    """The problems of one shell line (an empty list if it is right or not ours)."""
    try:
        tokens = shlex.split(line, comments=True)
    except ValueError as err:
        return [f"unparsable shell line ({err})"]
    i = 0
    while i < len(tokens) and (re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", tokens[i]) or tokens[i] in PREFIXES
                               or (tokens[i].startswith("-") and i > 0 and tokens[i - 1] in PREFIXES)):
        if tokens[i] == "nice" and i + 2 < len(tokens) and tokens[i + 1] == "-n":
            i += 3
            continue
        i += 1
    tokens = tokens[i:]
    if not tokens:
        return []
    head = Path(tokens[0]).name
    if head == "make":
        targets = makefile_targets()
        wanted = [t for t in tokens[1:] if not t.startswith("-") and "=" not in t]
        return [f"make {t}: no such Makefile target (known: {sorted(targets)})" for t in wanted if t not in targets]
    argv = None
    if head == "had-lightning":
        argv = tokens[1:]
    elif "-m" in tokens[:-1] and (re.match(r"^python(3(\.\d+)?)?$", head) or head == "torchrun"):
        module = tokens[tokens.index("-m") + 1]
        if module == "had_lightning":
            argv = tokens[tokens.index("-m") + 2:]
        elif module.startswith("had_lightning."):
            found = importlib.util.find_spec(module) is not None
            return [] if found else [f"python -m {module}: no such module"]
    if argv is None:
        return []
    args, error = _parse(argv)
    if error:
        return [error]
    if args is None:
        return []
    problems = []
    overrides = getattr(args, "overrides", None) or []
    for item in overrides:
        if (why := check_override(item)) is not None:
            problems.append(f"override {why}")
    if args.command in ("test", "ship") and overrides:
        from had_lightning.training.run import EVAL_OVERRIDE_GROUPS  # what an evaluation may change

        problems += [f"override {item!r}: {args.command} takes only {', '.join(g + '.*' for g in EVAL_OVERRIDE_GROUPS)}"
                     for item in overrides if item.split("=", 1)[0].split(".", 1)[0] not in EVAL_OVERRIDE_GROUPS]
    return problems


def check_imports(code: str) -> list[str]:
    """``from had_lightning... import NAME`` lines of a Python block that do not resolve."""
    import ast
    import importlib

    problems = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "had_lightning":
            try:
                module = importlib.import_module(node.module)
            except ImportError as err:
                problems.append(f"from {node.module} import ...: {err}")
                continue
            problems += [f"from {node.module} import {a.name}: no such name" for a in node.names
                         if not hasattr(module, a.name) and importlib.util.find_spec(f"{node.module}.{a.name}") is None]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "had_lightning" and importlib.util.find_spec(alias.name) is None:
                    problems.append(f"import {alias.name}: no such module")
    return problems


# ---- links ---------------------------------------------------------------------------------

def slug(heading: str) -> str:
    """GitHub's anchor of a heading's text."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links -> their text
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    kept = []
    for ch in text:
        if ch in (" ", "-", "_") or unicodedata.category(ch)[0] in ("L", "N"):
            kept.append("-" if ch == " " else ch)
    return "".join(kept)


def anchors(text: str) -> set[str]:
    out, seen = set(), {}
    in_code = False
    for line in text.splitlines():
        if FENCE.match(line):
            in_code = not in_code
            continue
        m = None if in_code else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def _prose(text: str) -> str:
    """``text`` without fenced blocks and inline code (links there are not links)."""
    lines, in_code = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            in_code = not in_code
            lines.append("")
            continue
        lines.append("" if in_code else re.sub(r"`[^`]*`", "", line))
    return "\n".join(lines)


LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_LINK = re.compile(r"^\s*\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+\"[^\"]*\")?\s*$", re.M)


def check_links(path: Path, text: str) -> list[str]:
    """Broken relative links (and anchors) of the Markdown ``text`` of ``path``."""
    problems = []
    prose = _prose(text)
    for target in [m.group(1) for m in LINK.finditer(prose)] + REF_LINK.findall(prose):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        if not file_part:  # #anchor: a heading of this page
            if anchor not in anchors(text):
                problems.append(f"{target}: {path.name} has no heading #{anchor}")
            continue
        dest = (path.parent / file_part).resolve()
        if not dest.exists():
            problems.append(f"{target}: no such file ({dest})")
            continue
        if anchor and dest.suffix == ".md":
            if anchor not in anchors(dest.read_text()):
                problems.append(f"{target}: {dest.name} has no heading #{anchor}")
    return problems


# ---- the tests ---------------------------------------------------------------------------

def _command_cases() -> list[tuple[str, str]]:
    cases = []
    for path in DOCS:
        for block in fenced_blocks(path, path.read_text()):
            if is_command_block(block):
                for line in command_lines(block.text):
                    cases.append((f"{path.relative_to(REPO)}:{block.line}", line))
    return cases


def test_there_are_guides_and_commands() -> None:
    names = {p.name for p in DOCS}
    assert {"README.md", "data.md", "training.md", "sweeps.md", "inference.md", "paper.md", "adding_a_method.md"} <= names
    lines = [line for _, line in _command_cases()]
    assert sum("had_lightning" in line for line in lines) >= 50 and any(line.startswith("make ") for line in lines)


def test_every_documented_command_is_real() -> None:
    problems = [f"{where}: {line}\n    {why}" for where, line in _command_cases() for why in check_line(line)]
    assert not problems, "\n".join(problems)


def test_every_documented_import_is_real() -> None:
    problems = [f"{path.relative_to(REPO)}:{block.line}: {why}" for path in DOCS
                for block in fenced_blocks(path, path.read_text()) if block.lang == "python"
                for why in check_imports(block.text)]
    assert not problems, "\n".join(problems)


def test_every_relative_link_resolves() -> None:
    problems = [f"{path.relative_to(REPO)}: {why}" for path in DOCS for why in check_links(path, path.read_text())]
    assert not problems, "\n".join(problems)


def test_the_readme_links_every_guide() -> None:
    readme = (REPO / "README.md").read_text()
    for path in DOCS[1:]:
        assert f"(docs/{path.name})" in readme, f"README does not link docs/{path.name}"


# ---- the checker's own tests: it must say no to wrong strings --------------------------

@pytest.mark.parametrize("line, says", [
    ("python -m had_lightning fitt", "invalid choice: 'fitt'"),
    ("python -m had_lightning test --run pretrained/had_default --bogus 3", "unrecognized arguments: --bogus"),
    ("python -m had_lightning reconstruct --run had_default --input a.csv", "--output"),  # a required option missing
    ("python -m had_lightning stream --backend cuda", "invalid choice: 'cuda'"),
    ("python -m had_lightning data prepare --workers two", "invalid int value"),
    ("python -m had_lightning fit train.max_epoch=5", "'train.max_epoch' is not a config key"),
    ("python -m had_lightning fit trainer.devics=4", "'trainer.devics' is not a config key"),
    ("python -m had_lightning fit train.max_epochs=five", "train.max_epochs"),
    ("python -m had_lightning fit experiment=papr", "no experiment 'papr'"),
    ("python -m had_lightning test --run x sampler.step=5", "'sampler.step' is not a config key"),
    ("python -m had_lightning test --run x train.max_epochs=5", "test takes only sampler.*, eval.*"),
    ("OMP_NUM_THREADS=1 srun python -m had_lightning fit \\\n    trainer.nodes=2", "'trainer.nodes' is not a config key"),
    ("torchrun --nproc-per-node=8 -m had_lightning fitt", "invalid choice"),
    ("had-lightning bench --quik", "unrecognized arguments: --quik"),
    ("python -m had_lightning.bench.no_such_module --out x", "no such module"),
    ("make fitt", "no such Makefile target"),
])
def test_the_checker_refuses_a_wrong_line(line: str, says: str) -> None:
    problems = [why for joined in command_lines(line) for why in check_line(joined)]
    assert problems and any(says in why for why in problems), problems


@pytest.mark.parametrize("line", [
    "python -m had_lightning fit train.max_epochs=5 han.latent_dim=128 -c my.yaml",
    "OMP_NUM_THREADS=1 nice -n 5 python -m had_lightning test --run pretrained/had_default --method had sampler.steps=5",
    "srun python -m had_lightning fit experiment=paper trainer.devices=8 trainer.num_nodes=2 trainer.strategy=ddp",
    "python -m had_lightning data prepare --source a.zip --unit cm --out cache/mine --all-split test",
    "make demo",
    "pip install -e .",  # not ours: nothing to check
])
def test_the_checker_takes_a_right_line(line: str) -> None:
    assert check_line(line) == []


def test_the_checker_reads_blocks_as_the_docs_write_them() -> None:
    text = ("x\n```bash\n$ python -m had_lightning fit \\\n    train.max_epochs=2   # two epochs\n# a comment\n```\n"
            "```\nmake test\n```\n```python\nprint('not a shell line')\n```\n")
    blocks = fenced_blocks(Path("x.md"), text)
    assert [b.lang for b in blocks] == ["bash", "", "python"]
    assert [is_command_block(b) for b in blocks] == [True, True, False]
    assert command_lines(blocks[0].text) == ["python -m had_lightning fit      train.max_epochs=2   # two epochs"]


def test_the_import_checker_refuses_a_wrong_import() -> None:
    assert check_imports("import had_lightning\nfrom had_lightning.geometry import matrix_to_rot6d\n") == []
    assert "no such name" in check_imports("from had_lightning.geometry import no_such_function\n")[0]
    assert check_imports("from had_lightning.no_such_package import x\n")
    assert "no such module" in check_imports("import had_lightning.no_such_module\n")[0]


def test_the_link_checker_refuses_a_broken_link(tmp_path: Path) -> None:
    (tmp_path / "other.md").write_text("# Other page\n\n## Table 1: HAD against the baselines\n\n```\n# not a heading\n```\n")
    page = tmp_path / "page.md"
    good = "[a](other.md) [b](other.md#table-1-had-against-the-baselines) [c](#here) [d](https://example.org/x)\n# Here\n"
    assert check_links(page, good) == []
    assert check_links(page, "`[not a link](nope.md)`\n") == []
    for bad, says in [("[a](nope.md)", "no such file"), ("[a](other.md#nope)", "no heading #nope"),
                      ("[a](other.md#not-a-heading)", "no heading"), ("![pic](images/none.png)", "no such file"),
                      ("[a](#missing)", "no heading #missing"), ("[ref]: gone/file.md", "no such file")]:
        problems = check_links(page, bad + "\n")
        assert problems and says in problems[0], (bad, problems)


def test_slugs_are_githubs() -> None:
    assert slug("Table 1: HAD against the baselines") == "table-1-had-against-the-baselines"
    assert slug("Precision: bf16 against fp32") == "precision-bf16-against-fp32"
    assert slug("The `--overlap` option, and [links](x.md)") == "the---overlap-option-and-links"
    assert anchors("# A\n# A\n") == {"a", "a-1"}
