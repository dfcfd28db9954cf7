"""SplatScan: indoor asset inventories from 360° drone video via 3D Gaussian Splatting.

The library half of the project: every stage of the method as plain functions over numpy
arrays and the files described in docs/formats.md. Nothing here imports a server package
except under ``splatscan.infra``.
"""

__version__ = "0.1.0"
