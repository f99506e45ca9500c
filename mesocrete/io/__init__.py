"""Reading and writing mesocrete objects (JSON for the viewer, the API and the CLI)."""

from .mesh_json import mesh_to_compact_dict, mesh_to_dict, write_mesh_json

__all__ = ["mesh_to_dict", "mesh_to_compact_dict", "write_mesh_json"]
