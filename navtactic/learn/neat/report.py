"""Pictures and tables of an evolved network: Figure 4.5 (network), Table 4.25, Figure 4.4 (layers).

Layers are depths: an input has depth 0, any other node one more than its deepest source (enabled
links only). Outputs are drawn on their own layer at the right. Table 4.25's "between" neurons are
hidden neurons on sparse depths (fewer than 5% of the hidden neurons, the thesis's "single scattered
hidden neurons"); the others are "hidden" neurons of a main layer.
"""

from __future__ import annotations

from pathlib import Path

from navtactic.artifacts import atomic_write, atomic_write_json

MAIN_LAYER_SHARE = 0.05


def depths(genome: dict) -> dict[int, int]:
    """Depth of every non-input node (longest path from the inputs over enabled links)."""
    links = [(c["in"], c["out"]) for c in genome["connections"] if c["enabled"]]
    sources: dict[int, list[int]] = {}
    for a, b in links:
        sources.setdefault(b, []).append(a)
    depth: dict[int, int] = {}

    def visit(k: int, stack: set[int]) -> int:
        if k < 0:
            return 0
        if k in depth:
            return depth[k]
        if k in stack:  # not feed-forward: cut the loop
            return 0
        stack.add(k)
        d = 1 + max((visit(a, stack) for a in sources.get(k, [])), default=0)
        stack.discard(k)
        depth[k] = d
        return d

    for n in genome["nodes"]:
        visit(n["key"], set())
    return depth


def structure(genome: dict, num_inputs: int) -> dict:
    """Table 4.25: neurons by type (input, hidden, between, output), their sum, and the links; plus the
    layer histogram of Figure 4.4 (neurons per depth)."""
    outputs = [0, 1, 2, 3]
    d = depths(genome)
    hidden = [n["key"] for n in genome["nodes"] if n["key"] not in outputs]
    per_depth: dict[int, int] = {}
    for k in hidden:
        per_depth[d[k]] = per_depth.get(d[k], 0) + 1
    main = {depth for depth, count in per_depth.items() if count >= max(1.0, MAIN_LAYER_SHARE * len(hidden))}
    n_main = sum(per_depth[x] for x in main)
    layers = [{"layer": "input", "neurons": num_inputs}]
    layers += [
        {"layer": f"depth {x}" + ("" if x in main else " (between)"), "neurons": per_depth[x]}
        for x in sorted(per_depth)
    ]
    layers.append({"layer": "output", "neurons": len(outputs)})
    return {
        "input": num_inputs,
        "hidden": n_main,
        "between": len(hidden) - n_main,
        "output": len(outputs),
        "sum": num_inputs + len(hidden) + len(outputs),
        "links": sum(1 for c in genome["connections"] if c["enabled"]),
        "layers": layers,
    }


def structure_markdown(s: dict) -> str:
    head = "| Type | Input | Hidden | Between | Output | Sum | Links |\n|---|---|---|---|---|---|---|\n"
    return (
        head + f"| Count | {s['input']:,} | {s['hidden']:,} | {s['between']:,} | {s['output']} | {s['sum']:,} | "
        f"{s['links']:,} |\n"
    )


def plot_network(genome: dict, num_inputs: int, path: Path, title: str = "") -> None:
    """Figure 4.5: inputs left, hidden nodes by depth, outputs right; links blue (+) / red (-), width |w|."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    d = depths(genome)
    outputs = [0, 1, 2, 3]
    last = max([d[k] for k in d if k not in outputs], default=0) + 1
    column: dict[int, list[int]] = {}
    for k in sorted(d):
        column.setdefault(last if k in outputs else d[k], []).append(k)
    xy: dict[int, tuple[float, float]] = {-(i + 1): (0.0, 1.0 - (i + 0.5) / num_inputs) for i in range(num_inputs)}
    for x, keys in column.items():
        for j, k in enumerate(keys):
            xy[k] = (x / last, 1.0 - (j + 0.5) / len(keys))
    segs, colours, widths = [], [], []
    wmax = max([abs(c["weight"]) for c in genome["connections"] if c["enabled"]], default=1.0) or 1.0
    for c in genome["connections"]:
        if c["enabled"] and c["in"] in xy and c["out"] in xy:
            segs.append([xy[c["in"]], xy[c["out"]]])
            colours.append("tab:blue" if c["weight"] >= 0 else "tab:red")
            widths.append(0.1 + 2.0 * abs(c["weight"]) / wmax)
    fig, ax = plt.subplots(figsize=(9, 7))
    ax.add_collection(LineCollection(segs, colors=colours, linewidths=widths, alpha=0.35))
    for kind, keys, colour in (
        ("input", [k for k in xy if k < 0], "turquoise"),
        ("hidden", [k for k in xy if k >= 0 and k not in outputs], "limegreen"),
        ("output", outputs, "orange"),
    ):
        pts = [xy[k] for k in keys if k in xy]
        if pts:
            ax.scatter(
                [p[0] for p in pts],
                [p[1] for p in pts],
                s=8 if kind == "input" else 30,
                c=colour,
                label=f"{kind} ({len(pts)})",
                zorder=3,
                edgecolors="none",
            )
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.legend(loc="upper center", ncol=3, bbox_to_anchor=(0.5, 1.05))
    ax.set_title(title, pad=28)
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def plot_layers(s: dict, path: Path) -> None:
    """Figure 4.4: neurons per layer (input, depths, output)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [row["layer"] for row in s["layers"]]
    counts = [row["neurons"] for row in s["layers"]]
    colours = ["turquoise"] + ["darkgreen" if "between" in n else "limegreen" for n in names[1:-1]] + ["orange"]
    fig, ax = plt.subplots(figsize=(max(5, 0.6 * len(names)), 4))
    bars = ax.bar(range(len(names)), counts, color=colours)
    ax.bar_label(bars, fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("number of neurons")
    ax.set_xlabel("type of layer")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def write_network_reports(genome: dict, num_inputs: int, directory: Path) -> dict:
    """network.png, layers.png and structure.json (Table 4.25 + Figure 4.4 data) into ``directory``."""
    directory = Path(directory)
    s = structure(genome, num_inputs)
    plot_network(
        genome,
        num_inputs,
        directory / "network.png",
        f"best genome: {s['sum']:,} neurons, {s['links']:,} links",
    )
    plot_layers(s, directory / "layers.png")
    atomic_write_json(directory / "structure.json", s)
    return s
