"""The relation graph: blocks as nodes, ACT and SUPP as labelled directed edges."""

from __future__ import annotations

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


GRAPHML_NS = "http://graphml.graphdrawing.org/xmlns"


def graph_to_graphml(g: nx.MultiDiGraph, name: str = "relations") -> str:
    """GraphML text of the relation graph: node data ``static`` (boolean), edge data ``relation`` ("act" or "supp").

    Written here rather than by networkx's writer, which wrote booleans as Python's True/False (XML Schema's
    boolean is true/false) and used each edge's multigraph key ("act", "supp") as its id, the same for many edges;
    edge ids are now e0, e1, ... in the graph's edge order. The key ids (d0, d1) are networkx's, as before.
    """
    from xml.sax.saxutils import escape, quoteattr

    lines = [
        "<?xml version='1.0' encoding='utf-8'?>",
        f'<graphml xmlns="{GRAPHML_NS}" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        f'xsi:schemaLocation="{GRAPHML_NS} {GRAPHML_NS}/1.0/graphml.xsd">',
        '  <key id="d0" for="node" attr.name="static" attr.type="boolean" />',
        '  <key id="d1" for="edge" attr.name="relation" attr.type="string" />',
        f'  <graph id={quoteattr(name)} edgedefault="directed">',
    ]
    for n, data in g.nodes(data=True):
        lines.append(f'    <node id={quoteattr(n)}><data key="d0">{"true" if data.get("static") else "false"}</data></node>')
    for k, (u, v, data) in enumerate(g.edges(data=True)):
        text = escape(data["relation"])
        lines.append(f'    <edge id="e{k}" source={quoteattr(u)} target={quoteattr(v)}><data key="d1">{text}</data></edge>')
    lines += ["  </graph>", "</graphml>"]
    return "\n".join(lines) + "\n"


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
