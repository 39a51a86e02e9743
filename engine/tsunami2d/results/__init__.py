"""HDF5 result files of a Tsunami2D run: the layout (format.py), the engine's writer (writer.py) and
everyone else's reader (reader.py).

Contract
--------
* One run writes one HDF5 file laid out after the H5MD 1.1 conventions (``/h5md`` root group,
  time-dependent groups holding ``step``, ``time`` and ``value`` datasets). The full layout is
  documented in ``docs/results-format.md``.
* **All numbers are SI** (m, s, kg, N, J; per unit width where the model is 2-D: N/m, N·m/m),
  whatever unit system the scene was written in. Every dataset carries a ``unit`` attribute
  (``"1"`` for dimensionless numbers, indices and text). The scene is stored verbatim (its own
  units) in ``/parameters/scene``; ``/parameters`` attribute ``units`` says which system that was.
* Data are appended while the run proceeds. The file is written as ``<path>.partial`` and only
  renamed (atomically, :func:`os.replace`) to ``<path>`` by :meth:`ResultWriter.close`; so a file at
  the final name is always closed and complete in structure. Root attribute ``status`` is
  ``"complete"``, ``"incomplete"`` (an error stopped the run; see ``diagnosis``) or
  ``"cancelled"``; a ``.partial`` file whose writer never closed it has ``status = "running"``
  and reads back as ``"incomplete"``.
* Only what a scene asks for is recorded; anything not recorded is simply absent from the file
  and reads back as ``None`` (or an empty dict / list).
* :func:`open_result` loads everything into numpy arrays and closes the file; the returned
  :class:`Result` and its parts are frozen dataclasses.
"""
