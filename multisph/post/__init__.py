"""Working with a finished (or running) run directory, after the simulation has written it.

- :mod:`multisph.post.results`: reading a run directory (frames, boundary, log, settings).
- :mod:`multisph.post.picture`: the matplotlib picture of particles coloured by a field, used
  for the picture of the last frame that ``multisph run`` writes and for every 2D frame.
- :mod:`multisph.post.render`: PNG frames and MP4 movies (``multisph render``).
- :mod:`multisph.post.export`: PLY, VTKHDF and CSV files, per-frame statistics and liquid
  surfaces (``multisph export``).
- :mod:`multisph.post.surface`: liquid surfaces reconstructed from the particles.
- :mod:`multisph.post.report`: the self-contained HTML report (``multisph report``).
"""
