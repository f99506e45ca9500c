"""mesocrete: 2D mesoscale simulation of concrete in uniaxial compression.

The science core: specimen schema, Voronoi geometry with graded aggregates, the
rigid-body-spring network and its solvers (rate-driven, explicit dynamic relaxation,
implicit Newton-Krylov). It imports nothing
from the web layers (backend/, worker/).
"""

#: Part of every run's cache key (spec hash + version): raised whenever the solver's answer
#: to the same spec changes, so the archive never serves a result the code no longer gives.
#: Versions and what changed in each: CHANGELOG.md.
__version__ = "0.13.0"

from .spec import SpecimenSpec  # noqa: E402
from .presets import preset, preset_names  # noqa: E402

__all__ = ["SpecimenSpec", "preset", "preset_names", "__version__"]
