"""The default ("balanced") pipeline: 6 eigenposes, fundamental-harmonic phase plane, balanced retargeting."""

import numpy as np
import pytest

from lfdkit.robots.humanoid import HumanoidSim
from lfdkit.subspace.cylindrical import CylindricalEmbedding, phase_steps
from lfdkit.subspace.learning import NominalController, run_episode
from lfdkit.subspace.walk import DEFAULT_PRESET, PRESETS, make_spec, prepare_gait, preset_space


@pytest.fixture(scope="module", params=["walk", "turn_left0"])
def clip_gait(request):
    gait, motion = prepare_gait(request.param)
    return request.param, gait, motion


def test_default_is_the_hyperdimensional_balanced_preset():
    assert DEFAULT_PRESET == "balanced"
    p = PRESETS["balanced"]
    assert p.n_components == 6 and p.phase_plane == "fundamental"
    spec = make_spec()
    assert spec.leg_damping == pytest.approx(0.3) and spec.leg_kv == pytest.approx(1.0) and spec.friction == pytest.approx(1.5)
    with pytest.raises(ValueError, match="retarget must be one of"):
        make_spec("nope")


def test_phase_is_monotone_on_the_clip_and_the_curve_reconstructs_it(clip_gait):
    _, gait, motion = clip_gait
    A = motion.angles
    Y = gait.eigenposes.transform(A)
    assert Y.shape[1] == 6 and gait.embedding.n_dims_ == 6
    phi = gait.embedding.to_cylindrical(Y)[:, 0]
    steps = phase_steps(phi)
    assert gait.embedding.phase_monotonic_ and np.all(steps > 0)
    # the phase follows time closely: every frame step within 25 % of the mean one
    assert steps.min() > 0.75 * 2 * np.pi / len(A) and steps.max() < 1.25 * 2 * np.pi / len(A)
    # the leading-eigenpose plane of Chalodhorn et al. steps backwards on the same eigenposes
    lead = CylindricalEmbedding(n_harmonics=8).fit(Y)
    assert not lead.phase_monotonic_
    # the embedded curve [r, h_1..h_4] = g(phi) reproduces the joint angles to < 1 degree RMS
    Q = gait.posture(gait.embedding.action_on_curve(phi))
    assert np.rad2deg(np.sqrt(np.mean((Q - A) ** 2))) < 1.0


def test_hyperdimensional_round_trip(clip_gait):
    _, gait, motion = clip_gait
    A = motion.angles
    eig, emb = gait.eigenposes, gait.embedding
    actions = emb.to_cylindrical(eig.transform(A))  # (phi, r, h_1..h_4)
    assert actions.shape == (len(A), 6)
    # posture(actions) is exactly the PCA round trip: the cylindrical change is invertible
    np.testing.assert_allclose(gait.posture(actions), eig.inverse_transform(eig.transform(A)), atol=1e-10)
    assert np.rad2deg(eig.reconstruction_rmse(A)) < 1.0
    # the phase is 2 pi-periodic in the postures
    shifted = actions.copy()
    shifted[:, 0] += 2 * np.pi
    np.testing.assert_allclose(gait.posture(shifted), gait.posture(actions), atol=1e-10)
    space = preset_space(gait)
    step = gait.phase_rate * 0.02
    assert space.min_phase_step == pytest.approx(0.9 * step) and space.eps_phi == pytest.approx(1.1 * step)


def test_full_scale_balanced_pattern_walks_and_turns(clip_gait):
    clip, gait, _ = clip_gait
    sim = HumanoidSim(make_spec())
    ep = run_episode(sim, gait, NominalController(lambda p: gait.embedding.g(p), gait.phase_rate * sim.control_dt), 1.0, 6.0, 2.0)
    assert not ep.fell and ep.distance > 0.6  # measured 0.95 (walk) / 0.92 m (turn) in 6 s
    path = ep.path_length(int(round(gait.period_s / sim.control_dt)))
    assert ep.distance - 1e-9 <= path < 1.5 * ep.distance + 0.5
    if clip == "turn_left0":  # the clip turns left 30 degrees a cycle; measured 120 degrees in 6 s
        assert ep.heading_change_deg > 60.0
    else:
        assert abs(ep.heading_change_deg) < 60.0
