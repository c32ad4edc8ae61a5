"""Studies across cells: the thesis's pipeline for any cell (:func:`run_pipeline`) and the comparison of
two cells (:func:`compare_cells`, with the eq. 3.24 check of :func:`eq324_check`)."""
from .any_cell import CellPipelineResult, run_pipeline, size_pack
from .cells import nmc_surrogate_cell
from .compare import compare_cells, eq324_check, ocv_window_stats

__all__ = ["run_pipeline", "size_pack", "CellPipelineResult", "compare_cells", "eq324_check", "ocv_window_stats",
           "nmc_surrogate_cell"]
