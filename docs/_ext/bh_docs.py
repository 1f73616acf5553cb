"""Sphinx extension of the bh-dyn-env docs: pages generated from the code at build time.

* One page per registered environment (every id of ``bh_dyn_env.ENV_IDS``), made of a summary
  read off a constructed env (spaces, episode limit, entry point) and the env card, the class
  docstring, verbatim except that heading levels are closed up (``## Episode End`` followed by
  ``#### Termination``, as Gymnasium's cards do, becomes ``##`` / ``###``).
* A picture of each robot and a GIF plus a frame strip of its reference gait, rendered headless
  (``MUJOCO_GL=egl``) by kinematic playback of ``env.unwrapped.reference``. Images are keyed by
  the model and reference fingerprints, so a rebuild renders nothing unless the robot or its
  gait changed.
* One API page per module of the ``bh_dyn_env`` package (found by ``pkgutil``), so a new
  module gets its page without editing the docs.

Everything lands in git-ignored ``generated/`` folders of the source tree. The functions
below are plain Python, so ``tests/test_docs.py`` uses them without running Sphinx.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import pkgutil
import re
from collections.abc import Iterable
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

DOCS_DIR = Path(__file__).resolve().parents[1]
ENV_PAGES_DIR = DOCS_DIR / "environments" / "generated"
API_PAGES_DIR = DOCS_DIR / "api" / "generated"
IMAGE_DIR = ENV_PAGES_DIR / "img"
PACKAGE = "bh_dyn_env"

# Sizes of the rendered images; the GIF plays the reference at GIF_FPS frames per second.
PICTURE_SIZE = (480, 480)
STRIP_SIZE = (200, 300)
STRIP_FRAMES = 8
GIF_SIZE = (320, 240)
GIF_SECONDS = 4.0
GIF_FPS = 10
IMAGE_FORMAT_VERSION = 2  # bump to re-render every image

_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})")
_HEADING = re.compile(r"^(#{1,6})(\s+.*)$")


# --------------------------------------------------------------------------- env cards
def env_class(env_id: str) -> type:
    """The class behind a registered id (its ``entry_point``)."""
    import gymnasium as gym

    import bh_dyn_env  # noqa: F401  (registers the ids)

    entry_point = gym.spec(env_id).entry_point
    if callable(entry_point):
        return entry_point
    module, _, name = entry_point.partition(":")
    return getattr(importlib.import_module(module), name)


def env_card(env_id: str) -> str:
    """The env card of an id: the class docstring, dedented, as Markdown."""
    doc = inspect.getdoc(env_class(env_id))
    if not doc:
        raise ValueError(f"{env_id}: its class {env_class(env_id).__qualname__} has no docstring (env card)")
    return doc


def close_heading_levels(markdown: str, top: int = 2) -> str:
    """Shift headings so the highest is ``top`` and none is more than one below its parent.

    Code blocks are left alone. Gymnasium's cards put ``####`` under ``##``; Sphinx (MyST)
    rejects a skipped level, and readers do not see a difference.
    """
    out, fence, stack = [], None, []  # stack: (original level, new level)
    for line in markdown.splitlines():
        match = _FENCE.match(line)
        if fence is None and match:
            fence = match.group(2)
        elif fence is not None and line.strip().startswith(fence[0] * len(fence)) and not line.strip("`~ "):
            fence = None
        elif fence is None:
            heading = _HEADING.match(line)
            if heading:
                level = len(heading.group(1))
                while stack and stack[-1][0] >= level:
                    stack.pop()
                new = top if not stack else stack[-1][1] + 1
                stack.append((level, new))
                line = "#" * new + heading.group(2)
        out.append(line)
    return "\n".join(out) + "\n"


def card_sections(markdown: str) -> dict[str, str]:
    """The card's text by top-level heading (``Description``, ``Action Space``, ...)."""
    sections: dict[str, list[str]] = {}
    current = None
    levels = [len(m.group(1)) for line in markdown.splitlines() if (m := _HEADING.match(line))]
    top = min(levels, default=2)
    for line in markdown.splitlines():
        heading = _HEADING.match(line)
        if heading and len(heading.group(1)) == top:
            current = heading.group(2).strip()
            sections[current] = []
        elif current is not None:
            sections[current].append(line)
    return {name: "\n".join(lines).strip() + "\n" for name, lines in sections.items()}


def markdown_tables(text: str) -> list[list[dict[str, str]]]:
    """The pipe tables of a Markdown text, each a list of rows keyed by header cell."""
    tables, block = [], []
    for line in [*text.splitlines(), ""]:
        if line.strip().startswith("|"):
            block.append(line.strip())
            continue
        if len(block) >= 2 and set(block[1].replace("|", "").strip()) <= set("-: "):
            header = [cell.strip() for cell in block[0].strip("|").split("|")]
            rows = [
                dict(zip(header, (c.strip() for c in row.strip("|").split("|")), strict=False)) for row in block[2:]
            ]
            tables.append(rows)
        block = []
    return tables


def _make(env_id: str, **kwargs):
    import gymnasium as gym
    import mo_gymnasium as mo_gym

    env = gym.make(env_id, disable_env_checker=True, **kwargs)
    if hasattr(env.unwrapped, "reward_space"):
        env.close()
        env = mo_gym.make(env_id, disable_env_checker=True, **kwargs)
    return env


def summary_table(env_id: str) -> str:
    """A Markdown table of facts read off a constructed env: spaces, limit, period, class."""
    import gymnasium as gym

    spec = gym.spec(env_id)
    env = _make(env_id)
    base = env.unwrapped
    multi = hasattr(base, "reward_space")
    cls = env_class(env_id)
    maker = "mo_gym.make" if multi else "gym.make"
    rows = [
        ("Action Space", f"`{env.action_space}`"),
        ("Observation Space", f"`{env.observation_space}`"),
    ]
    if multi:
        rows.append(("Reward Space", f"`{base.reward_space}`"))
    rows += [
        ("Make", f'`{maker}("{env_id}")`, or `{maker}("{PACKAGE}:{env_id}")` without `import {PACKAGE}`'),
        (
            "Episode limit",
            f"{spec.max_episode_steps} steps (`max_episode_steps`)" if spec.max_episode_steps else "none",
        ),
        ("Control period", f"{getattr(base, 'dt', float('nan')):g} s"),
        ("Class", f"{{py:class}}`{cls.__module__}.{cls.__qualname__}`"),
    ]
    if spec.kwargs:
        rows.append(("Registered kwargs", f"`{spec.kwargs}`"))
    env.close()
    lines = ["| | |", "| --- | --- |", *(f"| {name} | {value} |" for name, value in rows)]
    return "\n".join(lines) + "\n"


def env_page(env_id: str, images: dict[str, str] | None = None) -> str:
    """The Markdown page of one environment id."""
    parts = [f"(env-{env_id})=\n# {env_id}\n", summary_table(env_id)]
    if images:
        parts.append("")
        if "picture" in images:
            parts.append(
                f"```{{image}} {images['picture']}\n:alt: The {env_id} robot in its starting posture\n"
                ":width: 360px\n```\n"
            )
        if "gif" in images:
            parts.append(
                f"```{{figure}} {images['gif']}\n:alt: Reference gait of {env_id}\n\n"
                f"The reference gait of `{env_id}`, played back kinematically (its first "
                f"{GIF_SECONDS:g} s: the launch from the home posture and the first steps).\n```\n"
            )
        if "strip" in images:
            parts.append(
                f"```{{figure}} {images['strip']}\n:alt: Frames of one period of the reference gait\n\n"
                f"One period of the reference gait (two steps) in {STRIP_FRAMES} frames, left to right.\n```\n"
            )
    parts.append(close_heading_levels(env_card(env_id)))
    return "\n".join(part for part in parts if part is not None)


def env_summary(env_id: str) -> str:
    """One line on an id: its module's docstring summary, without the leading ``id:``."""
    module = inspect.getmodule(env_class(env_id))
    line = (inspect.getdoc(module) or "").split("\n", 1)[0].strip()
    head, sep, rest = line.partition(": ")
    return (rest if sep and head == env_id else line).rstrip(".")


def overview_table(env_ids: Iterable[str]) -> str:
    """A Markdown table of the ids, each linked to its page, with its one-line summary."""
    lines = ["| id | environment |", "| --- | --- |"]
    lines += [f"| [`{env_id}`](project:#env-{env_id}) | {env_summary(env_id)} |" for env_id in env_ids]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- rendering
def _camera(model, lookat, distance: float, azimuth: float, elevation: float):
    import mujoco

    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.distance = distance
    camera.azimuth = azimuth
    camera.elevation = elevation
    return camera


def image_key(env_id: str) -> str | None:
    """Fingerprint of the robot model and reference gait; ``None`` without a reference."""
    import numpy as np

    from bh_dyn_env.reference.trajectory import model_fingerprint

    env = _make(env_id)
    base = env.unwrapped
    reference = getattr(base, "reference", None)
    digest = hashlib.sha256(f"{IMAGE_FORMAT_VERSION}".encode())
    digest.update(model_fingerprint(base.model).encode())
    digest.update(np.ascontiguousarray(base.model.geom_size).tobytes())
    digest.update(np.ascontiguousarray(base.model.geom_rgba).tobytes())
    digest.update(str(getattr(reference, "key", "")).encode())
    env.close()
    return digest.hexdigest()[:16]


def render_images(env_id: str, out_dir: Path, gif: bool = True, strip_frames: int = STRIP_FRAMES) -> dict[str, Path]:
    """Render the robot picture and, when the env has a reference, its gait; returns the files.

    The picture shows the starting posture (``reset(seed=0)``). The gait images set the
    model to the samples of ``env.unwrapped.reference.qpos`` (a
    :class:`bh_dyn_env.reference.ReferenceTrajectory`) and render them with a free camera
    that follows the reference CoM from the robot's side.
    """
    import mujoco
    import numpy as np
    from PIL import Image

    from bh_dyn_env.reference import ReferenceTrajectory

    key = image_key(env_id)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = _make(env_id)
    env.reset(seed=0)
    base = env.unwrapped
    model, data = base.model, base.data
    files: dict[str, Path] = {}
    forward = np.asarray(getattr(getattr(base, "biped_spec", None), "forward", (0.0, 1.0, 0.0)), dtype=float)
    side_azimuth = float(np.degrees(np.arctan2(forward[1], forward[0]))) - 90.0  # looking at the robot's right

    def renderer(width: int, height: int) -> mujoco.Renderer:
        return mujoco.Renderer(model, height=height, width=width)

    root = int(model.body_rootid[1]) if model.nbody > 1 else 0
    com = data.subtree_com[root].copy()
    picture = out_dir / f"{key}-robot.png"
    if not picture.exists():
        with renderer(*PICTURE_SIZE) as r:
            r.update_scene(data, _camera(model, com * (1, 1, 0.75), 2.6, side_azimuth + 60.0, -12.0))
            Image.fromarray(r.render()).save(picture)
    files["picture"] = picture

    reference = getattr(base, "reference", None)
    if isinstance(reference, ReferenceTrajectory):
        scratch = mujoco.MjData(model)

        def frames(indices: Iterable[int], width: int, height: int, distance: float) -> list[np.ndarray]:
            table = reference.extended(max(indices) + 1)
            images = []
            with renderer(width, height) as r:
                for k in indices:
                    scratch.qpos[:] = table.qpos[k]
                    mujoco.mj_forward(model, scratch)
                    lookat = table.com[k] * (1, 1, 0.8)
                    r.update_scene(scratch, _camera(model, lookat, distance, side_azimuth, -8.0))
                    images.append(r.render())
            return images

        strip = out_dir / f"{key}-strip-{strip_frames}.png"
        if not strip.exists():
            start, period = reference.periodic_start, reference.period
            indices = [start + round(i * period / strip_frames) for i in range(strip_frames)]
            Image.fromarray(np.hstack(frames(indices, *STRIP_SIZE, distance=2.7))).save(strip)
        files["strip"] = strip
        if gif:
            animation = out_dir / f"{key}-gait.gif"
            if not animation.exists():
                every = max(1, round(1.0 / (GIF_FPS * reference.dt)))
                indices = list(range(0, round(GIF_SECONDS / reference.dt), every))
                images = [Image.fromarray(f) for f in frames(indices, *GIF_SIZE, distance=2.6)]
                images[0].save(animation, save_all=True, append_images=images[1:], duration=1000 // GIF_FPS, loop=0)
            files["gif"] = animation
    env.close()
    return files


# --------------------------------------------------------------------------- API pages
def package_modules() -> list[str]:
    """Every module of the package, packages first in each folder; ``__main__`` modules left out."""
    package = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(package.__path__, f"{PACKAGE}."):
        if info.name.rsplit(".", 1)[-1].startswith("_"):
            continue
        names.append(info.name)
    return sorted(names)


def api_page(module: str) -> str:
    """The API page of one module: its docstring and documented members via autodoc."""
    mod = importlib.import_module(module)
    is_package = hasattr(mod, "__path__")
    # autodoc writes reST, so it runs inside eval-rst: in a MyST directive its output would be
    # read as Markdown.
    lines = [f"# `{module}`\n", "```{eval-rst}", f".. automodule:: {module}"]
    if not is_package:
        lines += ["   :members:", "   :show-inheritance:"]
    lines.append("```\n")
    if is_package:
        children = [name for name in package_modules() if name.rpartition(".")[0] == module]
        if children:
            lines.append("Modules: " + ", ".join(f"[`{name}`]({name}.md)" for name in children) + ".\n")
    return "\n".join(lines)


# --------------------------------------------------------------------------- Sphinx glue
def _write(path: Path, text: str) -> None:
    """Write only when changed, so Sphinx does not rebuild unchanged pages."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _prune(folder: Path, keep: set[Path]) -> None:
    for path in folder.glob("*"):
        if path.is_file() and path not in keep:
            path.unlink()


def generate(app=None) -> None:
    """Write the env pages, their images and the API pages (Sphinx's ``builder-inited``)."""
    import bh_dyn_env

    render = app is None or app.config.bh_render_images
    pages, images = set(), set()
    for env_id in bh_dyn_env.ENV_IDS:
        files = render_images(env_id, IMAGE_DIR) if render else {}
        images.update(files.values())
        relative = {name: f"img/{path.name}" for name, path in files.items()}
        page = ENV_PAGES_DIR / f"{env_id}.md"
        _write(page, env_page(env_id, relative))
        pages.add(page)
    table = ENV_PAGES_DIR / "overview.inc"
    _write(table, overview_table(bh_dyn_env.ENV_IDS))
    pages.add(table)
    _prune(ENV_PAGES_DIR, pages)
    if render:
        _prune(IMAGE_DIR, images)
    modules = set()
    for module in package_modules():
        page = API_PAGES_DIR / f"{module}.md"
        _write(page, api_page(module))
        modules.add(page)
    _prune(API_PAGES_DIR, modules)


def _env_ids_of(obj) -> list[str]:
    import gymnasium as gym

    import bh_dyn_env

    return [
        env_id
        for env_id in bh_dyn_env.ENV_IDS
        if inspect.isclass(obj) and env_class(env_id) is obj and gym.spec(env_id)
    ]


def _point_env_classes_to_cards(app, what, name, obj, options, lines) -> None:
    """Env classes' docstrings are Markdown cards: the API page links to the env page instead."""
    if what != "class":
        return
    ids = _env_ids_of(obj)
    if ids:
        links = ", ".join(f":doc:`/environments/generated/{env_id}`" for env_id in ids)
        lines[:] = [f"The environment behind {links}; its card (the class docstring) is rendered there."]


_INLINE_MATH = re.compile(r"(?<![\\$\w])\$(?=\S)([^$\n]+?)(?<=\S)\$(?![\w$])")


def dollar_math_to_rst(lines: list[str]) -> list[str]:
    """``$x$`` and ``$$ ... $$`` (Markdown-style math) in a reST docstring, as reST math.

    Literal blocks (after ``::``) and doctest lines are left alone, so shell prompts and code
    keep their dollars.
    """
    out: list[str] = []
    literal_indent: int | None = None
    math: list[str] | None = None
    math_indent = 0
    for line in lines:
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if stripped and indent <= literal_indent:
                literal_indent = None
            else:
                out.append(line)
                continue
        if math is not None:
            if stripped.endswith("$$"):
                math.append(stripped[:-2])
                out += ["", " " * math_indent + ".. math::", ""]
                out += [" " * (math_indent + 3) + part for part in math if part.strip()] + [""]
                math = None
            else:
                math.append(stripped)
            continue
        if stripped.startswith("$$"):
            body = stripped[2:]
            math_indent = indent
            if body.endswith("$$") and len(body) >= 2:
                out += ["", " " * indent + ".. math::", "", " " * (indent + 3) + body[:-2], ""]
            else:
                math = [body]
            continue
        if stripped.startswith(">>>") or stripped.startswith("..."):
            out.append(line)
            continue
        out.append(_INLINE_MATH.sub(lambda m: f":math:`{m.group(1)}`", line))
        if stripped.endswith("::") and not stripped.startswith(".."):
            literal_indent = indent
    return out


def _docstring_math(app, what, name, obj, options, lines) -> None:
    lines[:] = dollar_math_to_rst(lines)


def setup(app):
    app.add_config_value("bh_render_images", True, "env")
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", _point_env_classes_to_cards)
    app.connect("autodoc-process-docstring", _docstring_math)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
