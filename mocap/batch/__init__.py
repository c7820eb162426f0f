"""One operation over many clips: ``mocap batch`` and ``mocap.batch.batch``.

``inputs`` turns files, folders and globs into (input, relative path) pairs and names each
input's outputs under the output folder; ``job`` runs one input in this process, through the
same code as the one-file command, and returns its manifest row; ``run`` lays the jobs out
over local worker processes (one per core, numba at one thread in each, the largest files
first) or a Dask cluster, writes ``manifest.jsonl`` as rows arrive and resumes from it.
"""

from mocap.batch.run import batch

__all__ = ["batch"]
