"""The relation graph: blocks as nodes, ACT and SUPP as labelled directed edges."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import networkx as nx

from relscene.relations.scene import id_key


def relation_graph(blocks, act, supp=()) -> nx.MultiDiGraph:
    """Graph of blocks with ACT (a acts on b) and SUPP (z supports x) edges.

    blocks : iterable of (id, static) pairs; act, supp : iterables of (src, dst).
    Nodes and edges are inserted in sorted order, so every export is deterministic.
    """
    import networkx as nx  # here: the CLI starts without networkx unless a graph is asked for

    g = nx.MultiDiGraph()
    for bid, static in sorted(blocks, key=lambda b: id_key(b[0])):
        g.add_node(bid, static=bool(static))
    for relation, pairs in (("act", act), ("supp", supp)):
        for src, dst in sorted(pairs, key=lambda p: (id_key(p[0]), id_key(p[1]))):
            g.add_edge(src, dst, key=relation, relation=relation)
    return g


def graph_to_json(g: nx.MultiDiGraph) -> dict:
    """Node-link JSON of the graph (networkx's format, edges under "links")."""
    import networkx as nx

    return nx.node_link_data(g, edges="links")


def graph_to_graphml(g: nx.MultiDiGraph) -> str:
    buf = io.BytesIO()
    import networkx as nx

    nx.write_graphml(g, buf, encoding="utf-8")
    return buf.getvalue().decode("utf-8")


def _dot_id(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def graph_to_dot(g: nx.MultiDiGraph, name: str = "relations") -> str:
    """Graphviz DOT text: ACT edges solid, SUPP edges dashed and bold, static blocks as boxes."""
    lines = [f"digraph {_dot_id(name)} {{", "  rankdir=BT;"]
    for n, data in g.nodes(data=True):
        shape = "box, style=filled, fillcolor=lightgrey" if data.get("static") else "ellipse"
        lines.append(f"  {_dot_id(n)} [shape={shape}];")
    for u, v, data in g.edges(data=True):
        style = 'style=dashed, penwidth=2, color="#c0392b", label="SUPP"' if data["relation"] == "supp" else 'label="ACT"'
        lines.append(f"  {_dot_id(u)} -> {_dot_id(v)} [{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
