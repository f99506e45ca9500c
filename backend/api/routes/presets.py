from __future__ import annotations

from fastapi import APIRouter, HTTPException

from backend.schemas import Message, PresetPublic, PresetsPublic
from mesocrete.presets import PAPER_RESULTS, preset, preset_description, preset_names

router = APIRouter(prefix="/presets", tags=["presets"])


def _public(name: str) -> PresetPublic:
    spec = preset(name)
    return PresetPublic(name=name, test=spec.loading.test,
                        description=preset_description(name),
                        width_mm=spec.geometry.width_mm, height_mm=spec.geometry.height_mm,
                        spec=spec.model_dump(mode="json"), paper=PAPER_RESULTS.get(name))


@router.get("", response_model=PresetsPublic)
def list_presets() -> PresetsPublic:
    """The paper's specimens C1–C5 (Table 2, uniaxial compression) and the lab tests (DT,
    BR, TPB, BX, BX05) and other concretes (HSC: high-strength, aggregates that crack), each with its test, its full SpecimenSpec and, where the paper
    reports them (§5.1), its results."""
    data = [_public(name) for name in preset_names()]
    return PresetsPublic(data=data, count=len(data))


@router.get("/{name}", response_model=PresetPublic, responses={404: {"model": Message}})
def get_preset(name: str) -> PresetPublic:
    key = name.upper()
    if key not in preset_names():
        raise HTTPException(404, "Preset not found")
    return _public(key)
