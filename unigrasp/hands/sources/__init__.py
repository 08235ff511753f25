"""Hands from this machine: the catalog of installed robot descriptions, procedural grippers (serial and
linkage), a high-poly test hand, and ``package://`` search paths. Command-line and training use only."""
