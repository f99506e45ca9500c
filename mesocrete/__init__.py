"""mesocrete: 2D mesoscale simulation of concrete in uniaxial compression.

The science core: specimen schema, Voronoi geometry with graded aggregates, the
rigid-body-spring network and its explicit dynamic-relaxation solver. It imports nothing
from the web layers (backend/, worker/).
"""

__version__ = "0.1.0"

from .spec import SpecimenSpec  # noqa: E402
from .presets import preset, preset_names  # noqa: E402

__all__ = ["SpecimenSpec", "preset", "preset_names", "__version__"]
