"""The live daemon's links at the edges (docs/service.md §6): MAVLink (pymavlink) and zenoh, in and out.

Each link's receive side runs on its own thread and hands decoded items to the work thread through a
drop-oldest :class:`service.links.ring.Ring`; its send side is called from the work thread only.
"""
