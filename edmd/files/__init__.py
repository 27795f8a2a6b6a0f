"""Files: the record of a run (:mod:`edmd.files.record`: :class:`Run` and the HDF5 run file,
with its schema and checksums) and what is made of it for other programs
(:mod:`edmd.files.exports`: a description, extended XYZ)."""
from .exports import describe, export_xyz
from .record import (
                     Checkpoint,
                     Run,
                     RunFile,
                     RunFileError,
                     Snapshots,
                     generator_from_state,
                     grains_fields,
                     grains_from_fields,
                     load,
                     read_run_file,
                     save_run,
                     transition_counts,
                     write_run_file,
)

__all__ = ["Checkpoint", "Run", "RunFile", "RunFileError", "Snapshots", "describe", "export_xyz",
           "generator_from_state", "grains_fields", "grains_from_fields", "load", "read_run_file",
           "save_run", "transition_counts", "write_run_file"]
