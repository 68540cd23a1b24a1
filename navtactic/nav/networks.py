"""Where road networks come from: the real ones in the SUMO wheel, generated recipes, and safe loading."""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import subprocess
import tomllib
import zlib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from navtactic.errors import NavtacticError

if TYPE_CHECKING:
    import sumolib

DATA = Path(str(resources.files("navtactic.nav") / "data"))
"""Shipped with the package: ``recipes.toml`` and the small hand-written networks under ``small/``."""
RECIPES = DATA / "recipes.toml"
CHECKOUT = Path(__file__).resolve().parents[2]
CACHE_ENV = "NAVTACTIC_CACHE"

# Real OSM-derived (and a few hand-made) networks shipped in eclipse-sumo under tools/game/.
WHEEL_NETWORKS: dict[str, tuple[str, str]] = {
    "DRT": ("DRT/osm.net.xml", "Berlin-Adlershof (OSM)"),
    "A10KW": ("A10KW/osm.net.xml", "A10 motorway ring near Berlin, Königs Wusterhausen (OSM)"),
    "bs3d": ("bs3d/bs.net.xml", "Braunschweig (OSM)"),
    "ingolstadt": ("fkk_in/ingolstadt.net.xml.gz", "Ingolstadt (OSM)"),
    "fokr_bs": ("fokr_bs_demo/fokr_bs.net.xml.gz", "Braunschweig research intersection"),
    "cross": ("cross/cross.net.xml", "single four-way crossing"),
    "square": ("square/square.net.xml", "square block"),
    "grid6": ("grid6/grid6.net.xml", "6x6 grid"),
    "kuehne": ("kuehne/kuehne.net.xml", "Kühne junction"),
}


def sumo_home() -> Path:
    """The SUMO installation inside the eclipse-sumo wheel."""
    try:
        import sumo
    except ImportError:
        raise NavtacticError("the eclipse-sumo package is not installed.") from None
    return Path(sumo.SUMO_HOME)


def sumo_binary(name: str) -> Path:
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise NavtacticError(f"the SUMO tool {name} is missing from {path.parent}.")
    return path


@dataclass(frozen=True)
class KnownNetwork:
    """A network known by a short name: where it lives or how it is made."""

    name: str
    kind: str  # "wheel" or "generated"
    about: str
    path: Path
    args: tuple[str, ...] = ()
    tool: str = "netgenerate"
    """The SUMO tool that builds a generated network: netgenerate, or netconvert for the small ones."""


@lru_cache(maxsize=1)
def _recipes() -> dict[str, dict]:
    return tomllib.loads(RECIPES.read_text(encoding="utf-8"))


def cache_dir() -> Path:
    """Where generated networks and compiled graphs are kept: ``$NAVTACTIC_CACHE`` when set, else the
    checkout's ``networks/cache/`` when navtactic runs from a checkout, else the per-user cache folder."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    if (CHECKOUT / "pyproject.toml").is_file() and (CHECKOUT / "networks").is_dir():
        return CHECKOUT / "networks" / "cache"
    import platformdirs

    return Path(platformdirs.user_cache_dir("navtactic")) / "networks"


def _recipe_args(recipe: dict) -> tuple[str, ...]:
    return tuple(str(a).replace("{data}", str(DATA)) for a in recipe["args"])


def _recipe_digest(tool: str, recipe: dict) -> str:
    """A digest of what a recipe builds from (tool, options, shipped input files), so that a changed
    recipe builds a new file instead of reusing a stale one."""
    h = hashlib.sha256(json.dumps([tool, list(recipe["args"])]).encode())
    for given, resolved in zip(recipe["args"], _recipe_args(recipe), strict=True):
        if str(given) != resolved:  # a shipped input file
            h.update(Path(resolved).read_bytes())
    return h.hexdigest()[:12]


def known_networks() -> list[KnownNetwork]:
    """Every network with a short name, real ones first."""
    game = sumo_home() / "tools" / "game"
    out = [
        KnownNetwork(name, "wheel", about, game / rel)
        for name, (rel, about) in WHEEL_NETWORKS.items()
        if (game / rel).exists()
    ]
    for name, recipe in _recipes().items():
        tool = recipe.get("tool", "netgenerate")
        out.append(
            KnownNetwork(
                name,
                "generated",
                recipe.get("about", ""),
                cache_dir() / f"{name}-{_recipe_digest(tool, recipe)}.net.xml",
                _recipe_args(recipe),
                tool,
            )
        )
    return out


def generate(net: KnownNetwork) -> Path:
    """Run a recipe's SUMO tool (netgenerate or netconvert) into the cache (once); return the network file."""
    if net.path.exists():
        return net.path
    net.path.parent.mkdir(parents=True, exist_ok=True)
    tmp = net.path.with_name(f".{net.path.name}.{os.getpid()}.tmp.net.xml")
    cmd = [str(sumo_binary(net.tool)), *net.args, "--output-file", str(tmp), "--no-warnings"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not tmp.exists():
        tmp.unlink(missing_ok=True)
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise NavtacticError(f"{net.tool} failed for recipe {net.name}: {last}")
    tmp.replace(net.path)
    return net.path


def resolve_network(spec: str | Path) -> Path:
    """A path to a .net.xml(.gz), or a known short name (case-insensitive) resolved to its file."""
    path = Path(spec)
    if path.exists():
        if not path.is_file():
            raise NavtacticError(f"network {spec} is a folder, not a .net.xml file.")
        return path
    names = {n.name.lower(): n for n in known_networks()}
    net = names.get(str(spec).lower())
    if net is None:
        import difflib

        close = difflib.get_close_matches(str(spec).lower(), list(names), n=3)
        hint = f" (did you mean {', '.join(names[c].name for c in close)}?)" if close else ""
        raise NavtacticError(
            f"network {spec} is neither a file nor a known network name{hint}; see 'navtactic networks list'."
        )
    return generate(net) if net.kind == "generated" else net.path


def is_known_network(path: Path) -> bool:
    """Whether ``path`` is one of the wheel's networks or a generated one in the cache."""
    path = path.resolve()
    if path.parent == cache_dir().resolve():
        return True
    game = (sumo_home() / "tools" / "game").resolve()
    return any(path == (game / rel).resolve() for rel, _ in WHEEL_NETWORKS.values())


def check_net_file(path: Path) -> None:
    """Refuse files that are not SUMO networks before sumolib sees them, and any with entity declarations.

    Reads the prolog up to the root element: a DOCTYPE or ENTITY there could expand to huge or external
    content, so such files are refused rather than parsed.
    """
    try:
        opener = gzip.open if path.read_bytes()[:2] == b"\x1f\x8b" else open
        with opener(path, "rb") as fh:
            head = fh.read(1 << 20)
    except (OSError, EOFError, zlib.error) as exc:
        raise NavtacticError(f"network {path} cannot be read ({exc.__class__.__name__}).") from None
    root = head.find(b"<net")
    prolog = head if root < 0 else head[:root]
    if b"<!DOCTYPE" in prolog.upper() or b"<!ENTITY" in prolog.upper():
        raise NavtacticError(f"network {path} declares a DOCTYPE or entities; refusing to expand them.")
    if root < 0 or not head.lstrip().startswith(b"<"):
        raise NavtacticError(f"{path} is not a SUMO network (no <net> element).")


def read_sumolib_net(path: Path, with_internal: bool = True) -> sumolib.net.Net:
    """Read a network with sumolib (routing cache off), turning parse errors into one sentence."""
    import xml.sax

    import sumolib

    check_net_file(path)
    try:
        net = sumolib.net.readNet(str(path), withInternal=with_internal, maxcache=0)
    except (xml.sax.SAXException, EOFError, OSError, zlib.error, KeyError, ValueError, IndexError) as exc:
        raise NavtacticError(f"network {path} is truncated or not valid SUMO XML ({exc.__class__.__name__}).") from None
    if not any(e.getFunction() == "" for e in net.getEdges()):
        raise NavtacticError(f"{path} is not a SUMO network with roads (no normal edges).")
    return net


def network_summary(path: Path) -> dict:
    """Junctions, normal edges, their lanes, and whether the network has a geo projection."""
    net = read_sumolib_net(path, with_internal=False)
    edges = [e for e in net.getEdges() if e.getFunction() == ""]
    junctions = [n for n in net.getNodes() if n.getType() != "internal"]
    return {
        "junctions": len(junctions),
        "edges": len(edges),
        "lanes": sum(e.getLaneNumber() for e in edges),
        "geo": bool(net.hasGeoProj()),
    }
