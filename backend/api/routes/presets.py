from __future__ import annotations

from fastapi import APIRouter, HTTPException

from backend.schemas import Message, PresetPublic, PresetsPublic
from mesocrete.presets import PAPER_RESULTS, PAPER_SPECIMENS, preset, preset_names

router = APIRouter(prefix="/presets", tags=["presets"])


def _public(name: str) -> PresetPublic:
    width, height, description = PAPER_SPECIMENS[name]
    return PresetPublic(name=name, description=description, width_mm=width, height_mm=height,
                        spec=preset(name).model_dump(mode="json"), paper=PAPER_RESULTS.get(name))


@router.get("", response_model=PresetsPublic)
def list_presets() -> PresetsPublic:
    """The paper's specimens C1–C5 (Table 2), each with its full SpecimenSpec and, where
    the paper reports them (§5.1), its results."""
    data = [_public(name) for name in preset_names()]
    return PresetsPublic(data=data, count=len(data))


@router.get("/{name}", response_model=PresetPublic, responses={404: {"model": Message}})
def get_preset(name: str) -> PresetPublic:
    key = name.upper()
    if key not in PAPER_SPECIMENS:
        raise HTTPException(404, "Preset not found")
    return _public(key)
