import json

import networkx as nx
import numpy as np

from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.graph import graph_to_dot, graph_to_graphml, graph_to_json, relation_graph
from relscene.wall import wall_scene


def test_relation_graph_edges_and_exports():
    g = relation_graph([("B", False), ("A", False), ("ground", True)], [("A", "B"), ("B", "ground")], [("B", "A")])
    assert list(g.nodes) == ["A", "B", "ground"]
    assert {(u, v, k) for u, v, k in g.edges(keys=True)} == {("A", "B", "act"), ("B", "ground", "act"), ("B", "A", "supp")}
    data = graph_to_json(g)
    assert json.loads(json.dumps(data))["nodes"][2] == {"static": True, "id": "ground"}
    back = nx.parse_graphml(graph_to_graphml(g))
    assert back.nodes["ground"]["static"] is True
    dot = graph_to_dot(g, "t")
    assert dot.startswith('digraph "t" {') and '"B" -> "A" [style=dashed' in dot and '"A" -> "B" [label="ACT"]' in dot


def test_graphml_is_valid_graphml_with_escaped_ids_and_unique_edge_ids():
    import xml.etree.ElementTree as ET

    odd = 'a&b <"c">'
    g = relation_graph([(odd, False), ("B", False), ("ground", True)], [(odd, "B"), ("B", "ground")], [("B", odd), (odd, "B")])
    text = graph_to_graphml(g, "scene & co")
    ns = {"g": "http://graphml.graphdrawing.org/xmlns"}
    root = ET.fromstring(text.encode())  # the standard library's parser: the text is well-formed XML
    graph = root.find("g:graph", ns)
    assert graph.get("id") == "scene & co" and graph.get("edgedefault") == "directed"
    statics = {n.get("id"): n.find("g:data", ns).text for n in graph.findall("g:node", ns)}
    assert statics == {odd: "false", "B": "false", "ground": "true"}  # XML Schema booleans, not Python's True/False
    edges = graph.findall("g:edge", ns)
    assert [e.get("id") for e in edges] == ["e0", "e1", "e2", "e3"]  # unique, where networkx wrote "act" or "supp"
    # A -> B twice (ACT and SUPP): two edges, each with its relation; networkx's reader gets the same multigraph back
    assert sorted((e.get("source"), e.get("target"), e.find("g:data", ns).text) for e in edges) == sorted(
        [(odd, "B", "act"), ("B", "ground", "act"), ("B", odd, "supp"), (odd, "B", "supp")]
    )
    back = nx.parse_graphml(text, force_multigraph=True)
    assert back.nodes[odd]["static"] is False and back.nodes["ground"]["static"] is True
    assert sorted((u, v, d["relation"]) for u, v, d in back.edges(data=True)) == sorted(
        (u, v, d["relation"]) for u, v, d in g.edges(data=True)
    )


def test_wall_is_static_deterministic_and_layered():
    a, b = wall_scene(60, 7, jitter=0.0004), wall_scene(60, 7, jitter=0.0004)
    assert all(np.array_equal(x.p_WB, y.p_WB) and np.array_equal(x.R_WB, y.R_WB) for x, y in zip(a.blocks, b.blocks, strict=True))
    assert len(a.blocks) == 60
    contacts = contact_network(a)  # raises if anything floats or interpenetrates
    act = act_relations(contacts, a.tolerances)
    # every carton acts on the ground or on a carton below it
    assert {x for x, _ in act} == {blk.id for blk in a.blocks}
    for x, y in act:
        if y != "ground":
            assert a.block(x).p_WB[2] > a.block(y).p_WB[2]
