"""The hands layer, by role.

- :mod:`unigrasp.hands.upload`: everything that touches an uploaded file before it is trusted (XML safety,
  archives, the bundle's path confinement, mesh limits). The service's attack surface is this folder.
- :mod:`unigrasp.hands.model`: from a trusted bundle to a :class:`~unigrasp.hands.model.hand.Hand`
  (descriptions, the loader, fingers, pads, kinematics, export).
- :mod:`unigrasp.hands.sources`: where hands come from on this machine (the catalog of installed
  packages, procedural grippers, ROS-style package search paths). The service never reads these for an
  upload.
"""
