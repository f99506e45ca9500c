"""Studies built on the science core, one module per job:

  grid         the speed-versus-error grid (which settings are run): convergence_grid
  metrics      errors of a run against a reference, per question (modulus/peak/full)
  convergence  run the grid, Pareto fronts, recommendations, mesh dependence
  report       table, CSV, JSON, plotly figure, markdown of a convergence study
"""

from .grid import FACTORS, ConvergenceGrid, StudyPoint, convergence_grid

__all__ = ["FACTORS", "ConvergenceGrid", "StudyPoint", "convergence_grid"]
