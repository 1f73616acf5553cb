"""The docs' code examples run, and the env cards agree with the code they describe.

Examples are collected, not listed: every fenced code block of every ``docs/**/*.md`` page,
every code block of every env card (the class docstring of each id in ``ENV_IDS``), and the
doctests and literal blocks of every module's docstrings (they are rendered in the API pages).

* ``python`` blocks run, the blocks of one page in order and in one namespace, as a reader
  follows the page, in a fresh working folder.
* Shell blocks (``bash``, ``console``) must say how they are tested, with a MyST comment line
  right above the fence: ``% test: run`` runs each command in the page's working folder, and
  ``% test: cli`` (for commands too long to run) checks that the program exists and that
  every ``--option`` it uses appears in its ``--help``.
* Docstrings: ``>>>`` examples run as doctests; a ``::`` literal block must compile as Python
  or pass the ``cli`` check.

Building the site itself (``sphinx-build -W``) is CI's docs step; the page generators are
tested here without Sphinx.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import bh_dyn_env

markdown_it = pytest.importorskip("markdown_it")

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))
import bh_docs  # noqa: E402

PYTHON = {"python", "py", "python3"}
SHELL = {"bash", "sh", "shell", "console"}
MARKERS = {"run", "cli"}
_MARKER = re.compile(r"^%\s*test:\s*(\S+)\s*$")
# Programs whose first argument is a subcommand with its own --help.
SUBCOMMANDS = {"wandb", "git", "tensorboard"}
SHELL_BUILTINS = {"cd", ".", "source", "export", "mkdir", "ls", "cat", "echo", "rm", "cp"}
# Programs of an optional extra that the README's install line leaves out; CI installs them.
OPTIONAL_PROGRAMS = {"sphinx-build": "docs"}


@dataclass(frozen=True)
class Block:
    """A code block: where it is, its language, its text and its ``% test:`` marker."""

    source: str
    line: int
    lang: str
    code: str
    marker: str | None

    def where(self) -> str:
        return f"{self.source}:{self.line}"


def code_blocks(text: str, source: str) -> list[Block]:
    """The code blocks of a Markdown text (CommonMark, as MyST reads it), with their markers.

    A marker is a MyST comment line ``% test: NAME`` on the line just above the fence.
    """
    parser = markdown_it.MarkdownIt("commonmark")
    lines = text.splitlines()
    blocks = []
    for token in parser.parse(text):
        if token.type not in ("fence", "code_block"):
            continue
        start = token.map[0]
        info = token.info.strip()
        if info.startswith("{code-block}") or info.startswith("{code}"):
            info = info.split(maxsplit=1)[1] if " " in info else ""
        lang = info.split()[0].lower() if info else ""
        marker = None
        if start > 0 and (match := _MARKER.match(lines[start - 1].strip())):
            marker = match.group(1)
        kind = lang if token.type == "fence" else "indented"
        blocks.append(Block(source, start + 1, kind, token.content, marker))
    return blocks


def docs_pages() -> list[Path]:
    """Every hand-written Markdown page of the docs (generated pages come from the env cards)."""
    skip = ("_build", "generated")
    return sorted(p for p in DOCS.rglob("*.md") if not any(part in skip for part in p.relative_to(DOCS).parts))


def page_id(path: Path) -> str:
    return str(path.relative_to(DOCS))


# --------------------------------------------------------------------------- running blocks
def shell_commands(block: Block) -> list[str]:
    """The commands of a shell block: ``$ `` lines of ``console``, else every line; joins ``\\``."""
    lines = block.code.splitlines()
    if block.lang == "console":
        lines = [line[2:] for line in lines if line.startswith("$ ")]
    commands, current = [], ""
    for line in lines:
        stripped = line.strip()
        if not current and (not stripped or stripped.startswith("#")):
            continue
        if stripped.endswith("\\"):
            current += stripped[:-1] + " "
            continue
        commands.append(current + stripped)
        current = ""
    return commands


def _split_commands(command: str) -> list[list[str]]:
    """The simple commands of a line joined by ``&&``, ``;`` or ``|``, without ``VAR=value`` prefixes."""
    words = shlex.split(command, comments=True)
    out, current = [], []
    for word in [*words, "&&"]:
        if word in ("&&", ";", "||", "|"):
            while current and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", current[0]):
                current.pop(0)
            if current:
                out.append(current)
            current = []
        else:
            current.append(word)
    return out


def check_cli(command: str, cwd: Path) -> None:
    """The program of each simple command exists and knows every option the command passes."""
    for words in _split_commands(command):
        program = words[0]
        if program in SHELL_BUILTINS:
            continue
        if program == "pip" or words[:3] == ["python", "-m", "pip"]:
            _check_pip(words)
            continue
        if program in ("python", "python3"):
            if words[1] == "-m":
                module = words[2]
                assert importlib.util.find_spec(module) is not None, f"{command!r}: no module {module}"
                help_cmd, rest = [sys.executable, "-m", module, "--help"], words[3:]
            else:
                script = ROOT / words[1]
                assert script.is_file(), f"{command!r}: no script {words[1]}"
                help_cmd, rest = [sys.executable, str(script), "--help"], words[2:]
        else:
            path = shutil.which(program, path=_path())
            if path is None and program in OPTIONAL_PROGRAMS:
                pytest.skip(f"{program} is not installed: pip install -e '.[{OPTIONAL_PROGRAMS[program]}]'")
            assert path is not None, f"{command!r}: no program {program}"
            sub = [words[1]] if program in SUBCOMMANDS and len(words) > 1 else []
            help_cmd, rest = [path, *sub, "--help"], words[1 + len(sub) :]
        result = subprocess.run(help_cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=_environment(cwd))
        assert result.returncode == 0, f"{' '.join(help_cmd)} failed:\n{result.stdout}\n{result.stderr}"
        help_text = result.stdout + result.stderr
        for word in rest:
            if word.startswith("-") and word != "-":
                option = word.split("=", 1)[0]
                assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", help_text), (
                    f"{command!r}: {option} is not an option of {' '.join(help_cmd[:-1])}"
                )


def _check_pip(words: list[str]) -> None:
    """``pip install -e ".[a,b]"``: the extras exist in pyproject.toml."""
    text = (ROOT / "pyproject.toml").read_text()
    section = text.split("[project.optional-dependencies]", 1)[1].split("\n[", 1)[0]
    extras = set(re.findall(r"^([\w-]+)\s*=", section, flags=re.MULTILINE))
    for word in words:
        for match in re.finditer(r"\.\[([\w,\-]+)\]", word):
            for extra in match.group(1).split(","):
                assert extra in extras, f"pip extra {extra!r} is not in pyproject.toml"


def _path() -> str:
    return os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])


def _settings(cwd: Path) -> dict[str, str]:
    """What examples run with: headless rendering, plots to files, offline W&B in ``cwd``."""
    return {
        "PATH": _path(),
        "MUJOCO_GL": "egl",
        "MPLBACKEND": "Agg",
        "WANDB_MODE": "offline",
        "WANDB_SILENT": "true",
        "WANDB_DIR": str(cwd),
    }


def _environment(cwd: Path) -> dict[str, str]:
    """The environment of a command: this process's, with the settings, and without the
    address of a W&B service that an in-process run may have started (it is not the command's)."""
    env = {key: value for key, value in os.environ.items() if key != "WANDB_SERVICE"}
    env.update(_settings(cwd))
    return env


def workdir(tmp_path: Path) -> Path:
    """A fresh folder that sees the repository's benchmarks and docs, as a reader's checkout would."""
    for name in ("benchmarks", "docs"):
        if (ROOT / name).exists():
            (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def run_blocks(blocks: list[Block], cwd: Path, namespace: dict | None = None) -> dict:
    """Run a page's blocks in order in ``cwd``; Python blocks share one namespace."""
    namespace = {"__name__": "__docs__"} if namespace is None else namespace
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        for block in blocks:
            if block.lang in PYTHON:
                try:
                    exec(compile(block.code, block.where(), "exec"), namespace)
                except Exception as error:
                    raise AssertionError(f"the example at {block.where()} failed: {error!r}") from error
            elif block.lang in SHELL:
                assert block.marker in MARKERS, (
                    f"{block.where()}: a shell block needs '% test: run' or '% test: cli' on the line above its fence"
                )
                for command in shell_commands(block):
                    if block.marker == "cli":
                        check_cli(command, cwd)
                        continue
                    result = subprocess.run(
                        ["bash", "-euo", "pipefail", "-c", command],
                        cwd=cwd,
                        capture_output=True,
                        text=True,
                        timeout=600,
                        env=_environment(cwd),
                    )
                    assert result.returncode == 0, (
                        f"{block.where()}: {command!r} exited {result.returncode}\n{result.stdout[-3000:]}\n"
                        f"{result.stderr[-3000:]}"
                    )
            elif block.lang == "indented":
                raise AssertionError(f"{block.where()}: an indented code block; use a fenced block with a language")
    finally:
        os.chdir(previous)
    return namespace


@pytest.fixture
def docs_environment(monkeypatch, tmp_path):
    """The environment examples run in: headless rendering, offline W&B, a fresh folder."""
    cwd = workdir(tmp_path)
    for name, value in _settings(cwd).items():
        monkeypatch.setenv(name, value)
    _reset_wandb()
    monkeypatch.delenv("WANDB_SERVICE", raising=False)
    yield cwd
    _reset_wandb()


def _reset_wandb() -> None:
    """W&B reads its settings (the run folder among them) once per process: start afresh per page."""
    if "wandb" in sys.modules:
        wandb = sys.modules["wandb"]
        if wandb.run is not None:
            wandb.finish()
        wandb.teardown()


# --------------------------------------------------------------------------- the examples
@pytest.mark.parametrize("page", docs_pages(), ids=page_id)
def test_page_examples_run(page, docs_environment):
    """Every code block of a docs page runs (Python) or passes its shell check."""
    run_blocks(code_blocks(page.read_text(), page_id(page)), docs_environment)


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_env_card_examples_run(env_id, docs_environment):
    """Every code block of an env card runs."""
    run_blocks(code_blocks(bh_docs.env_card(env_id), f"{env_id} card"), docs_environment)


def _docstrings(module_name: str) -> list[tuple[str, str]]:
    """(qualified name, docstring) of a module and the objects it defines."""
    module = importlib.import_module(module_name)
    found = [(module_name, inspect.getdoc(module) or "")]
    for name, obj in vars(module).items():
        if getattr(obj, "__module__", None) != module_name or name.startswith("_"):
            continue
        found.append((f"{module_name}.{name}", inspect.getdoc(obj) or ""))
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and inspect.getdoc(member) and member.__doc__:
                    found.append((f"{module_name}.{name}.{attr}", inspect.getdoc(member)))
    return found


def literal_blocks(docstring: str) -> list[str]:
    """The reST literal blocks (after a paragraph ending in ``::``) of a docstring."""
    lines, blocks, i = docstring.splitlines(), [], 0
    while i < len(lines):
        if lines[i].rstrip().endswith("::") and not lines[i].lstrip().startswith(".."):
            indent = len(lines[i]) - len(lines[i].lstrip())
            j, body = i + 1, []
            while j < len(lines) and (not lines[j].strip() or len(lines[j]) - len(lines[j].lstrip()) > indent):
                body.append(lines[j])
                j += 1
            text = textwrap.dedent("\n".join(body)).strip()
            if text:
                blocks.append(text)
            i = j
        else:
            i += 1
    return blocks


ENV_CLASSES = {bh_docs.env_class(env_id) for env_id in bh_dyn_env.ENV_IDS}


@pytest.mark.parametrize("module", bh_docs.package_modules())
def test_docstring_examples(module, docs_environment):
    """Doctests in a module's docstrings pass; literal blocks compile or name real commands."""
    mod = importlib.import_module(module)
    finder, runner = doctest.DocTestFinder(), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(mod, module):
        runner.run(test)
    assert runner.failures == 0, f"{runner.failures} doctest(s) failed in {module}"
    for name, docstring in _docstrings(module):
        if any(name.endswith(f".{cls.__qualname__}") for cls in ENV_CLASSES if cls.__module__ == module):
            continue  # env cards are Markdown, tested above
        for text in literal_blocks(docstring):
            try:
                compile(text, name, "exec")
            except SyntaxError:
                for command in shell_commands(Block(name, 0, "bash", text, "cli")):
                    check_cli(command, docs_environment)


# --------------------------------------------------------------------------- the test machinery fails
def test_a_failing_example_fails(tmp_path):
    """A Python block that raises fails its page, naming the block."""
    text = "# Page\n\n```python\nx = 1\n```\n\n```python\nassert x == 2\n```\n"
    with pytest.raises(AssertionError, match="page.md:7"):
        run_blocks(code_blocks(text, "page.md"), tmp_path)


def test_blocks_share_a_page_namespace(tmp_path):
    """Later blocks of a page see earlier ones, as a reader's session would."""
    text = "```python\nx = 41\n```\n\nText.\n\n```python\ny = x + 1\n```\n"
    assert run_blocks(code_blocks(text, "page.md"), tmp_path)["y"] == 42


def test_shell_blocks_need_a_marker(tmp_path):
    """A shell block without '% test: run' or '% test: cli' is rejected; the markers are read."""
    with pytest.raises(AssertionError, match="needs '% test: run'"):
        run_blocks(code_blocks("```bash\necho hi\n```\n", "page.md"), tmp_path)
    blocks = code_blocks("% test: run\n```bash\ntrue\n```\n\n% test: cli\n```console\n$ ls -l\nout\n```\n", "p")
    assert [(b.lang, b.marker) for b in blocks] == [("bash", "run"), ("console", "cli")]
    assert shell_commands(blocks[1]) == ["ls -l"]
    with pytest.raises(AssertionError, match="exited 3"):
        run_blocks(code_blocks("% test: run\n```bash\nexit 3\n```\n", "page.md"), tmp_path)


def test_cli_check_catches_unknown_options(tmp_path):
    """The cli check rejects an option the program does not have, and a missing module."""
    check_cli("python -m bh_dyn_env.evaluation --seeds 2", tmp_path)
    with pytest.raises(AssertionError, match="--no-such-option"):
        check_cli("python -m bh_dyn_env.evaluation --no-such-option 1", tmp_path)
    with pytest.raises(AssertionError, match="no module"):
        check_cli("python -m bh_dyn_env.no_such_module", tmp_path)
    with pytest.raises(AssertionError, match="not in pyproject"):
        check_cli('pip install -e ".[no-such-extra]"', tmp_path)


def test_indented_code_blocks_are_rejected(tmp_path):
    """An indented code block cannot say its language, so it is neither highlighted nor run."""
    with pytest.raises(AssertionError, match="indented code block"):
        run_blocks(code_blocks("Text:\n\n    x = 1\n", "page.md"), tmp_path)


def test_literal_blocks_are_found():
    """reST literal blocks are extracted from a docstring, and only those."""
    doc = "Summary.\n\nRun this::\n\n    python -m x --y\n    more\n\nAfter.\n\n.. note:: not a block\n"
    assert literal_blocks(doc) == ["python -m x --y\nmore"]


# --------------------------------------------------------------------------- cards agree with code
def _card_chain(env_id: str) -> list[str]:
    """The env's card and the cards of its bases (a card may say 'all arguments of ...')."""
    return [
        inspect.getdoc(cls) or ""
        for cls in bh_docs.env_class(env_id).__mro__
        if cls.__module__.startswith("bh_dyn_env")
    ]


def _make(env_id: str, **kwargs):
    return bh_docs._make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_card_has_every_section(env_id):
    """Each card has Description, Arguments and Version History, and its own or inherited others."""
    cards = [bh_docs.card_sections(card) for card in _card_chain(env_id)]
    own = cards[0]
    for section in ("Description", "Arguments", "Version History"):
        assert section in own, f"{env_id}: its card has no '## {section}'"
    for section in ("Action Space", "Observation Space", "Rewards", "Starting State", "Episode End"):
        assert any(section in card for card in cards), f"{env_id}: no card in its class chain has '## {section}'"


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_card_arguments_match_signature(env_id):
    """Every keyword of the constructor (for the MO classes, which pass ``**kwargs`` on, their scalar base's) is
    in the Arguments table with its default."""
    documented = {}
    for card in _card_chain(env_id):
        for table in bh_docs.markdown_tables(bh_docs.card_sections(card).get("Arguments", "")):
            for row in table:
                documented.setdefault(row.get("Parameter", "").strip("`"), row)
    parameters = _named_parameters(bh_docs.env_class(env_id))
    assert parameters, f"{env_id}: no constructor in its class chain names its arguments"
    for name, parameter in parameters.items():
        assert name in documented, f"{env_id}: argument {name} is not in the card's Arguments table"
        default = parameter.default
        shown = documented[name].get("Default", "").strip("`")
        if isinstance(default, bool | int | float | str) and not isinstance(default, np.ndarray):
            assert _same_value(shown, default), f"{env_id}: {name} defaults to {default!r}, the card says {shown}"


def _named_parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The named arguments of the first ``__init__`` in the class chain that has any."""
    for klass in cls.__mro__:
        parameters = {
            name: parameter
            for name, parameter in inspect.signature(klass.__init__).parameters.items()
            if name != "self" and parameter.kind not in (parameter.VAR_KEYWORD, parameter.VAR_POSITIONAL)
        }
        if parameters:
            return parameters
    return {}


def _same_value(shown: str, default) -> bool:
    if isinstance(default, str):
        return shown.strip("\"'") == default
    if isinstance(default, bool):
        return shown == str(default)
    try:
        return float(shown) == float(default)
    except ValueError:
        return False


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_card_action_table_matches_model(env_id):
    """The Action Space table names the actuated joints in order, with their torque ranges."""
    card = next((c for c in _card_chain(env_id) if "Action Space" in bh_docs.card_sections(c)), None)
    tables = bh_docs.markdown_tables(bh_docs.card_sections(card)["Action Space"]) if card else []
    assert tables, f"{env_id}: no action table"
    rows = tables[0]
    env = _make(env_id)
    model = env.unwrapped.model
    assert len(rows) == env.action_space.shape[0] == model.nu
    name_column = next(key for key in rows[0] if key.startswith("Name"))
    for i, row in enumerate(rows):
        joint = model.joint(int(model.actuator_trnid[i, 0])).name
        assert row[name_column] == joint, f"{env_id}: action {i} drives {joint}, the card says {row[name_column]}"
        assert (
            float(row["Control Min"]) == env.action_space.low[i]
            and float(row["Control Max"]) == env.action_space.high[i]
        )
        torque = next((v for k, v in row.items() if k.startswith("Torque range")), None)
        if torque is not None:
            low, high = (float(x) for x in torque.split(" to "))
            gear = model.actuator_gear[i, 0]
            assert (low, high) == pytest.approx((gear * env.action_space.low[i], gear * env.action_space.high[i]))
    env.close()


@pytest.mark.parametrize("env_id", ["bh-dyn-v0", "mo-bh-dyn-v0"])
def test_card_joint_range_table_matches_model(env_id):
    """The joint-range table's "This model" column is the model's range of each joint on both sides."""
    tables = [
        table
        for card in _card_chain(env_id)
        for section in bh_docs.card_sections(card).values()
        for table in bh_docs.markdown_tables(section)
        if table and "This model" in table[0]
    ]
    assert len(tables) == 1, f"{env_id}: {len(tables)} joint-range tables"
    model = _make(env_id).unwrapped.model
    checked = set()
    for row in tables[0]:
        low, high = (float(x) for x in row["This model"].split(" to "))
        kind, _, axes = row["Joint"].partition(" ")  # "ankle roll, pitch": both axes of the ankle
        for axis in axes.split(", ") if "," in axes else [axes]:
            for side in ("right", "left"):
                name = "_".join(filter(None, (side, kind, axis.replace(" ", "_"))))
                np.testing.assert_allclose(model.joint(name).range, (low, high), err_msg=name)
                checked.add(name)
    hinges = {model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
    assert checked == hinges  # every hinge of the model is in the table


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_card_observation_slices_match(env_id):
    """The slices of the Observation Space table tile the observation in the documented order."""
    card = next((c for c in _card_chain(env_id) if "Observation Space" in bh_docs.card_sections(c)), None)
    tables = bh_docs.markdown_tables(bh_docs.card_sections(card)["Observation Space"]) if card else []
    assert tables, f"{env_id}: no observation table"
    env = _make(env_id)
    structure = {k: v for k, v in env.unwrapped.observation_structure.items() if k != "skipped_qpos" and v}
    spans, start = [], 0
    for size in structure.values():
        spans.append((start, start + size))
        start += size
    assert start == env.observation_space.shape[0]
    documented = [tuple(int(x) for x in row["Slice"].split(":")) for row in tables[0]]
    assert documented == spans, f"{env_id}: the card's slices {documented} are not the observation's {spans}"
    env.close()


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_card_names_every_info_key(env_id):
    """Every key of the step and reset info, reward terms included, is named in the card."""
    text = "\n".join(_card_chain(env_id))
    env = _make(env_id)
    _, info = env.reset(seed=0)
    keys = set(info)
    _, _, _, _, info = env.step(env.action_space.sample())
    keys |= set(info)
    env.close()
    missing = sorted(key for key in keys if f"`{key}`" not in text)
    assert not missing, f"{env_id}: info keys missing from the card: {missing}"


# --------------------------------------------------------------------------- page generation
def test_heading_levels_are_closed_up():
    """A skipped heading level is closed up; headings in code blocks are left alone."""
    text = "## A\n#### B\n```python\n# not a heading\n```\n## C\n### D\n##### E\n"
    assert bh_docs.close_heading_levels(text) == "## A\n### B\n```python\n# not a heading\n```\n## C\n### D\n#### E\n"


@pytest.mark.parametrize("env_id", bh_dyn_env.ENV_IDS)
def test_env_page(env_id):
    """The page has the id as title, spaces read off the env, and the whole card."""
    page = bh_docs.env_page(env_id, {"picture": "img/x.png"})
    env = _make(env_id)
    assert page.splitlines()[1] == f"# {env_id}"
    assert f"`{env.action_space}`" in page and f"`{env.observation_space}`" in page
    if hasattr(env.unwrapped, "reward_space"):
        assert f"`{env.unwrapped.reward_space}`" in page
    assert f"{gym.spec(env_id).max_episode_steps} steps" in page
    assert "img/x.png" in page
    for section in bh_docs.card_sections(bh_docs.env_card(env_id)):
        assert f"## {section}" in page
    env.close()


def test_api_pages_cover_every_module():
    """Every module of the package, new ones included, gets an automodule page."""
    modules = bh_docs.package_modules()
    for expected in ("bh_dyn_env", "bh_dyn_env.registration", "bh_dyn_env.reference.lipm", "bh_dyn_env.rewards"):
        assert expected in modules
    assert not [m for m in modules if m.endswith("__main__")]
    page = bh_docs.api_page("bh_dyn_env.reference.lipm")
    assert "```{eval-rst}\n.. automodule:: bh_dyn_env.reference.lipm\n   :members:" in page


def test_images_render(tmp_path):
    """The robot picture and a gait strip render headless, are not blank, and are cached."""
    from PIL import Image

    files = bh_docs.render_images(bh_dyn_env.ENV_IDS[0], tmp_path, gif=False, strip_frames=2)
    assert set(files) == {"picture", "strip"}
    for path in files.values():
        pixels = np.asarray(Image.open(path).convert("RGB"), dtype=float)
        assert pixels.std() > 10, f"{path.name} looks blank"
    stamp = files["picture"].stat().st_mtime_ns
    assert bh_docs.render_images(bh_dyn_env.ENV_IDS[0], tmp_path, gif=False, strip_frames=2) == files
    assert files["picture"].stat().st_mtime_ns == stamp


def test_docstring_math_becomes_rst_math():
    """Markdown-style math in a reST docstring renders as math; literal blocks keep their dollars."""
    lines = ["Adds $K_r x$ and", "", "$$R = a", "+ b$$", "", "Run::", "", "    echo $HOME $x$", ">>> '$y$'"]
    out = bh_docs.dollar_math_to_rst(lines)
    assert out[0] == "Adds :math:`K_r x` and"
    assert ".. math::" in out and "   R = a" in out and "   + b" in out
    assert "    echo $HOME $x$" in out and ">>> '$y$'" in out
