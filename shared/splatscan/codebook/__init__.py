"""The 3D object codebook (paper §3.2-3.3): associate per-view 2D masks into 3D objects.

Steps, each in its own module: 2A ``inliers``, 2B ``semantic_merge``, 2C/2E ``weights``,
2D ``spatial_merge``, 2F ``voting``, 3A ``object_filter``, 3B ``outliers``; the GAGA baseline
in ``gaga``; the stage entry ``build.run_codebook``; the result directory in ``result``.
"""
