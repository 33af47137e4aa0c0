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
