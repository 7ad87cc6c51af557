"""The contact model is chosen from contact.kind in one place; the env asks it, never
the kind."""

from __future__ import annotations

import numpy as np
import pytest

from lunarexp.config import compose
from lunarexp.contact.model import CONTACT_MODELS, contact_class, is_granular, make_contact
from lunarexp.contact.rigid import RigidContact
from lunarexp.contact.soft import RFT3DContact, RFTContact


def test_each_preset_gets_its_model_and_only_the_soil_model_is_granular():
    for preset, cls, granular in (
        ("rigid", RigidContact, False),
        ("soft", RFTContact, True),
        ("soft_report", RFTContact, True),
        ("rft3d", RFT3DContact, True),
    ):
        cfg = compose([f"contact={preset}"])
        model = make_contact(cfg, num_envs=3)
        assert type(model) is cls and is_granular(cfg) is granular
        # a run's stored config, as the report reads it back: a plain mapping
        assert is_granular({"contact": {"kind": cfg.contact.kind.value}}) is granular
        assert model.soil_offset_m == (float(cfg.contact.soil_depth_m) if granular else 0.0)
        assert model.initial_friction(np.random.default_rng(0)).shape == (3,)


def test_every_registered_kind_resolves_and_an_unknown_one_is_named():
    assert set(CONTACT_MODELS) == {"rigid", "rft", "rft3d"}
    for kind in CONTACT_MODELS:
        assert contact_class(kind).kind == kind
    with pytest.raises(KeyError, match="contact.kind 'wet_sand': no such contact model"):
        contact_class("wet_sand")


def test_the_soil_redraws_zeta_on_reset_within_its_range():
    cfg = compose(["contact=soft", "contact.zeta_range=[1.0e5,4.0e5]"])
    model = make_contact(cfg, num_envs=64)
    assert (model.zeta == 2.08e5).all()
    model.reset(np.arange(32), np.random.default_rng(1))
    assert ((model.zeta[:32] >= 1.0e5) & (model.zeta[:32] <= 4.0e5)).all()
    assert len(np.unique(model.zeta[:32])) == 32 and (model.zeta[32:] == 2.08e5).all()
