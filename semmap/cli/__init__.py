"""The ``semmap`` command line.

    semmap demo                      the full pipeline on simulated buildings
    semmap reproduce [EXPERIMENT]    the published evaluation on COLD-semCTG
    semmap search                    Latin Hypercube parameter search
    semmap map                       a semantic map from your robot's recordings
    semmap recognize INPUT --out F   the recognized objects of a recording, to map many times
    semmap serve MODEL               the semantic map in a web page, where a person names places
    semmap export MODEL              a saved map for Foxglove (MCAP) or RViz (ROS 2 bag)
    semmap show | label | query      what a saved model holds, name its places, ask it the way
    semmap ask MODEL                 the places whose names would help most
    semmap data download cold        fetch the COLD-semCTG files into the user cache
    semmap compile                   the kernels compiled ahead of time

:mod:`.parser` builds the parser (the only place that knows argparse); one
module per command (:mod:`.reproduce`, :mod:`.mapping`, :mod:`.names`, ...)
turns its options into plain arguments of the library; :mod:`.entry` runs it.
"""
from .entry import main
from .parser import build_parser

__all__ = ["main", "build_parser"]
