"""Elastic solids (:mod:`multisph.solids.base`) and their methods, selected per material by
``elastic = { method = ... }``."""

from multisph.solids.base import ElasticMethod, ElasticSolids, elastic_materials
from multisph.solids.becker2009 import Becker2009
from multisph.solids.kugelstadt2021 import Kugelstadt2021
from multisph.solids.peer2018 import Peer2018

ELASTIC_METHODS: dict[str, type[ElasticMethod]] = {
    "becker2009": Becker2009,
    "peer2018": Peer2018,
    "kugelstadt2021": Kugelstadt2021,
}

__all__ = ["ELASTIC_METHODS", "ElasticMethod", "ElasticSolids", "elastic_materials"]
