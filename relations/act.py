"""ACT relations from separating planes (Proposition 1, with z up)."""

from __future__ import annotations

import numpy as np

from relscene.relations.contacts import Contact
from relscene.relations.tolerances import Tolerances


def act_of(c: Contact, tol: Tolerances = Tolerances()) -> tuple[str, str] | None:
    """(acting, reacting) for one contact, or None across a vertical separating plane.

    The normal points from c.a to c.b. If it points down (n_z < 0), c.a lies on
    the +z side of the plane: c.a acts on c.b. Planes whose normal is within
    tol.vertical_deg of horizontal are vertical and carry no ACT.
    """
    nz = float(c.n_W[2])
    if abs(nz) <= tol.sin_vertical:
        return None
    return (c.a, c.b) if nz < 0 else (c.b, c.a)


def act_relations(contacts, tol: Tolerances = Tolerances()) -> tuple[tuple[str, str], ...]:
    """ACT(A, B) pairs of all contacts, in contact order: act_of of each, its tests done on all normals at once."""
    contacts = list(contacts)
    nz = np.array([c.n_W[2] for c in contacts], dtype=float)
    acts, down = (np.abs(nz) > tol.sin_vertical).tolist(), (nz < 0).tolist()
    return tuple([(c.a, c.b) if d else (c.b, c.a) for c, a, d in zip(contacts, acts, down, strict=True) if a])
