import warnings

import mujoco
import numpy as np
import pytest

from lfdkit.datasets.mocap import load_deepmimic_clip
from lfdkit.robots.humanoid import JOINT_NAMES, HumanoidSim, level_ankles
from lfdkit.subspace.retargeting import retarget_deepmimic


@pytest.fixture(scope="module")
def sim():
    return HumanoidSim()


@pytest.fixture(scope="module")
def walk():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return retarget_deepmimic(load_deepmimic_clip("walk"))


def test_retarget_reports_missing_joints():
    with pytest.warns(UserWarning, match="chest"):
        motion = retarget_deepmimic(load_deepmimic_clip("walk"))
    assert set(motion.unmapped) == {"chest", "neck"}


def test_retargeted_walk_is_plausible(walk, sim):
    assert walk.angles.shape == (38, 20) and np.all(np.isfinite(walk.angles))
    assert np.all(walk.angles >= sim.joint_lower - 1e-9) and np.all(walk.angles <= sim.joint_upper + 1e-9)
    knee = walk.angles[:, JOINT_NAMES.index("left_knee")]
    assert np.deg2rad(50) < knee.max() - knee.min() < np.deg2rad(90)  # human knee swing
    # left and right legs are half a cycle apart
    r = walk.angles[:, JOINT_NAMES.index("right_knee")]
    assert np.allclose(np.roll(knee, 19), r, atol=np.deg2rad(8))


def test_level_ankles_keeps_soles_level(walk, sim):
    m, d = sim.model, sim.data
    Q = level_ankles(walk.angles + 0.1)
    for q in Q[::7]:
        d.qpos[:] = m.qpos0
        d.qpos[sim._qadr] = q
        mujoco.mj_kinematics(m, d)
        for side in ("left", "right"):
            normal = d.geom_xmat[m.geom(f"{side}_foot").id].reshape(3, 3)[:, 2]
            np.testing.assert_allclose(normal, [0, 0, 1], atol=1e-9)


def test_frontal_hip_roll_places_the_ankles(walk, sim):
    from lfdkit.robots.humanoid import frontal_hip_roll

    m, d = sim.model, sim.data
    rng = np.random.default_rng(0)
    target = np.column_stack([0.045 + 0.02 * rng.uniform(-1, 1, 38), -0.045 + 0.02 * rng.uniform(-1, 1, 38)])
    Q = frontal_hip_roll(walk.angles, target)
    for t in range(0, 38, 5):
        d.qpos[:] = m.qpos0
        d.qpos[sim._qadr] = Q[t]
        mujoco.mj_kinematics(m, d)
        torso = d.xpos[sim._torso]
        for k, side in enumerate(("left", "right")):
            ankle = d.xpos[m.body(f"{side}_ankle").id]
            assert ankle[1] - torso[1] == pytest.approx(target[t, k], abs=1e-9)


def test_sway_retargeting_shifts_the_pelvis_over_the_stance_foot(sim):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clip = load_deepmimic_clip("walk")
        sway = retarget_deepmimic(clip, lateral="sway")
        flat = retarget_deepmimic(clip, lateral="clip")
    m, d = sim.model, sim.data

    def stance_offset(angles):
        """Mean |lateral distance| pelvis -> lower sole over the cycle."""
        out = []
        for q in angles:
            d.qpos[:] = m.qpos0
            d.qpos[sim._qadr] = q
            mujoco.mj_kinematics(m, d)
            feet = [d.geom_xpos[m.geom(f"{s}_foot").id] for s in ("left", "right")]
            low = min(feet, key=lambda p: p[2])
            out.append(abs(low[1] - d.xpos[sim._torso][1]))
        return np.mean(out)

    # the clip's hip rolls, widened to the hip width, keep the pelvis ~ at the hip width from the stance sole;
    # the retargeted sway brings it clearly closer
    assert stance_offset(sway.angles) < stance_offset(flat.angles) - 0.01
    with pytest.raises(ValueError, match="lateral must be"):
        retarget_deepmimic(clip, lateral="nope", warn=False)


def test_lipm_sway_solves_the_pendulum_equation():
    from lfdkit.subspace.retargeting import lipm_sway

    T, period, zc = 200, 1.2, 0.28
    t = np.arange(T) * period / T
    Omega, w2 = 2 * np.pi / period, 9.81 / zc
    zmp = np.sign(np.sin(Omega * t)) * 0.045  # square wave: feet at +/- 4.5 cm
    y = lipm_sway(zmp, period, zc)
    # first harmonic: closed form gain w^2 / (w^2 + Omega^2) of the square wave's 4/pi amplitude
    a1 = 2.0 / T * np.sum(y * np.sin(Omega * t))
    assert a1 == pytest.approx(0.045 * 4 / np.pi * w2 / (w2 + Omega**2), rel=1e-3)
    # a smooth ZMP: y'' = w^2 (y - p) checked by periodic finite differences
    p = 0.03 * np.sin(Omega * t) + 0.01 * np.cos(3 * Omega * t)
    y = lipm_sway(p, period, zc)
    h = period / T
    ydd = (np.roll(y, -1) - 2 * y + np.roll(y, 1)) / h**2
    np.testing.assert_allclose(ydd, w2 * (y - p), atol=2e-3 * np.abs(w2 * (y - p)).max())


def test_lipm_retargeting_puts_the_com_over_the_stance_sole(sim):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = retarget_deepmimic(load_deepmimic_clip("walk"), lateral="lipm")
    assert np.all(np.isfinite(motion.angles)) and motion.clipped_fraction < 0.01
    m, d = sim.model, sim.data
    dz, lateral = [], []
    for q in motion.angles:
        d.qpos[:] = m.qpos0
        d.qpos[sim._qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        feet = [d.geom_xpos[m.geom(f"{s}_foot").id] for s in ("left", "right")]
        dz.append(feet[0][2] - feet[1][2])
        low = feet[int(feet[1][2] < feet[0][2])]
        lateral.append(abs(d.subtree_com[sim._torso][1] - low[1]))
    dz = np.abs(np.array(dz))
    assert dz.max() > 0.03  # a swing foot that clears the floor
    # in single support the CoM is over the stance sole (half width 37.5 mm)
    assert np.max(np.array(lateral)[dz > 0.02]) < 0.0375


def test_clean_footholds_stay_put_in_stance_and_advance_one_stride():
    from lfdkit.subspace.lipm import _clean_footholds, _clean_swing

    T = 40
    t = np.arange(T)
    clearance = np.where((t >= 5) & (t < 18), 0.03, 0.0)
    clearance[11] = 0.0  # a one-frame dip is bridged
    swing, height = _clean_swing(clearance)
    assert swing.sum() == 13 and swing[5] and swing[17] and not swing[18]
    assert height.max() <= 0.03 + 1e-12 and np.all(height[~swing] == 0.0)
    raw = 0.01 * t + 0.002 * np.sin(t)  # a skating foot
    x = _clean_footholds(raw, swing, stride=0.4)
    assert np.ptp(x[18:]) == 0.0 and np.ptp(x[:5]) == 0.0  # fixed in stance
    assert x[18] - x[4] == pytest.approx(0.4)  # one stride further after the swing
    assert np.all(np.diff(x[4:19]) >= 0)


def test_lipm_steps_retarget_has_exact_double_support():
    import mujoco

    from lfdkit.datasets.mocap import load_deepmimic_clip
    from lfdkit.robots.humanoid import HumanoidSpec, humanoid_mjcf

    spec = HumanoidSpec()
    mo = retarget_deepmimic(load_deepmimic_clip("walk"), spec, lateral="lipm", knee_bend=0.5, footsteps=True, fold_pelvis_yaw=True, warn=False)
    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES]
    feet = [model.geom(f"{s}_foot").id for s in ("left", "right")]
    z = []
    for q in mo.angles:
        data.qpos[:] = model.qpos0
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        z.append([data.geom_xpos[f][2] for f in feet])
    z = np.array(z)
    low = z.min(axis=1)
    # constant pelvis height over the stance foot (bent knee): exact where the leg reaches; at the
    # longest strides (4 of 38 frames) the stance leg is out of reach by up to ~5 mm
    assert np.mean(low - low.min() < 1e-4) > 0.85 and np.ptp(low) < 0.006
    both = np.all(z - low[:, None] < 1e-4, axis=1)
    assert both.sum() >= 2  # frames where both soles are on the floor
    knees = mo.angles[:, [JOINT_NAMES.index("left_knee"), JOINT_NAMES.index("right_knee")]]
    # bent in stance; the longest strides still straighten the trailing / landing leg (knee stop) in ~1/3 of frames
    assert np.mean(np.all(knees > 0.05, axis=1)) > 0.6 and np.median(knees) > 0.3


def test_constant_hip_yaw_and_smoothing_options():
    import warnings

    from lfdkit.datasets.mocap import load_deepmimic_clip

    clip = load_deepmimic_clip("walk")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        base = retarget_deepmimic(clip)
        m = retarget_deepmimic(clip, hip_yaw="constant", smooth_harmonics=3)
    for side in ("left", "right"):
        col = JOINT_NAMES.index(f"{side}_hip_yaw")
        assert np.ptp(base.angles[:, col]) > 1e-3  # the clip's yaw does vary
        assert np.ptp(m.angles[:, col]) < 1e-9
    # nothing above the third harmonic survives in the joints the ranges did not clip
    sim = HumanoidSim()
    inside = np.all((m.angles > sim.joint_lower + 1e-9) & (m.angles < sim.joint_upper - 1e-9), axis=0)
    assert inside.sum() >= 15
    F = np.fft.rfft(m.angles[:, inside], axis=0)
    assert np.max(np.abs(F[4:])) < 1e-9 * len(m.angles)
    assert np.max(np.abs(F[1:4])) > 1e-2
    with pytest.raises(ValueError, match="hip_yaw"):
        retarget_deepmimic(clip, hip_yaw="zero", warn=False)
    with pytest.raises(ValueError, match="smooth_harmonics"):
        retarget_deepmimic(clip, smooth_harmonics=0, warn=False)
