"""The demonstrator's frames against ground truth it did not render: each visible marker's
true 3-D point projects onto that marker's pixels (MuJoCo's segmentation renderer and ray
caster decide what is visible and where), the depth there is the true depth within the
Kinect's error; and the grasp trajectories are smooth, within the human joint limits and
never pass through the object."""

import colorsys

import mujoco
import numpy as np
import pytest

from hand_sim.demonstrator import Demonstrator
from hand_sim.demonstrator_scene import MARKER_COLOURS, MARKER_GROUP, marker_finger
from hand_sim.grasp_trajectories import GRASPS

# Khoshelham & Elberink 2012: f ~580 px, b ~7.5 cm, 1/8 px disparity steps; 0.06 px noise
F_IR, BASELINE, STEP, SIGMA_D = 580.0, 0.075, 0.125, 0.06


def depth_bound(z):
    """|error| allowed at depth z: 4 sigma of disparity noise plus half a step, in depth,
    and the 0.5 mm of rounding to whole millimetres."""
    return z**2 / (F_IR * BASELINE) * (4 * SIGMA_D + STEP / 2) + 0.0005


def ray_sphere_depth(direction, centre, radius):
    """Depth (optical z) where the ray t * direction (direction z = 1) enters the sphere."""
    a = direction @ direction
    b = direction @ centre
    disc = b * b - a * (centre @ centre - radius**2)
    return (b - np.sqrt(disc)) / a if disc >= 0 else np.nan


def hue_distance(rgb_a, rgb_b):
    ha = colorsys.rgb_to_hsv(*rgb_a)[0]
    hb = colorsys.rgb_to_hsv(*rgb_b)[0]
    return min(abs(ha - hb), 1 - abs(ha - hb)) * 360


@pytest.fixture(scope="module")
def segmenter():
    cache = {}

    def segment(demo):
        key = id(demo.model)
        if key not in cache:
            cache[key] = mujoco.Renderer(demo.model, demo.intrinsics.height,
                                         demo.intrinsics.width)
            cache[key].enable_segmentation_rendering()
        renderer = cache[key]
        renderer.update_scene(demo.data, camera="kinect")
        return renderer.render()

    yield segment
    for renderer in cache.values():
        renderer.close()


@pytest.mark.parametrize("grasp", ["cylindrical", "lateral", "precision", "pinch", "top"])
def test_markers_project_onto_their_pixels_with_true_depth(grasp, segmenter):
    checked = occluded = valid_depth = 0
    with Demonstrator(grasp, drift=0.05, seed=7) as demo:
        cam_pos = demo.data.cam_xpos
        groups = np.ones(6, dtype=np.uint8)
        groups[MARKER_GROUP] = 0  # ray cast against everything but the markers
        k_inv = np.linalg.inv(demo.intrinsics.K)
        for t in (0.2, 1.6, 3.2, 5.0):
            frame = demo.frame(t)
            seg = segmenter(demo)
            pos = cam_pos[demo.camera_id]
            for i, name in enumerate(demo.marker_names):
                site = mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_SITE, name)
                geom = mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_GEOM, f"{name}_geom")
                radius = demo.model.geom_size[geom, 0]
                world = demo.data.site_xpos[site]
                # the published point is the site, in the optical frame
                assert np.linalg.norm(frame.markers[i]) == pytest.approx(
                    np.linalg.norm(world - pos), abs=1e-9)
                direction = world - pos
                dist = np.linalg.norm(direction)
                # Clearly visible: the ray to its centre meets this marker first, and any
                # other surface on that ray lies half a radius or more behind the marker's
                # front (a marker half sunk into a neighbouring link shows only a sliver).
                first, gid = np.array([-1], dtype=np.int32), np.array([-1], dtype=np.int32)
                mujoco.mj_ray(demo.model, demo.data, pos, direction / dist, None, 1, -1, first)
                hit = mujoco.mj_ray(demo.model, demo.data, pos, direction / dist, groups, 1,
                                    -1, gid)
                if first[0] != geom or 0 <= hit < dist - 0.5 * radius:
                    occluded += 1
                    continue
                u, v = demo.intrinsics.project(frame.markers[i:i + 1])[0]
                if not (2 <= u < demo.intrinsics.width - 2 and 2 <= v < demo.intrinsics.height - 2):
                    continue
                col, row = int(round(u)), int(round(v))
                assert tuple(seg[row, col]) == (geom, int(mujoco.mjtObj.mjOBJ_GEOM)), (
                    f"{grasp} t={t}: {name} projects to ({u:.1f}, {v:.1f}), which shows "
                    f"{seg[row, col]}")
                pixel = frame.rgb[row, col] / 255.0
                colour = MARKER_COLOURS[marker_finger(name)]
                assert hue_distance(pixel, colour) < 25, (name, pixel, colour)
                assert colorsys.rgb_to_hsv(*pixel)[1] > 0.45, (name, pixel)
                truth = ray_sphere_depth(k_inv @ np.array([col, row, 1.0]), frame.markers[i],
                                         radius)
                measured = frame.depth_mm[row, col] / 1000.0
                # a depth edge within a pixel (a marker peeking past a nearer finger): the
                # Kinect's edge pixels take a neighbour's depth (Nguyen et al. 2012)
                near = frame.true_depth[row - 1:row + 2, col - 1:col + 2]
                edge = np.ptp(near) > demo.kinect.noise.edge_jump_m
                if measured > 0 and not edge:
                    valid_depth += 1
                    assert abs(measured - truth) <= depth_bound(truth), (name, measured, truth)
                assert frame.true_depth[row, col] == pytest.approx(truth, abs=1e-3)
                checked += 1
    assert checked >= 30, (checked, occluded)
    assert valid_depth >= 0.7 * checked  # some markers sit in a finger's projector shadow
    assert occluded > 0 or grasp in ("lateral",)  # the hand and object do hide markers


def test_hand_is_at_the_requested_distance():
    for distance in (0.7, 0.8):
        with Demonstrator("open_close", distance=distance) as demo:
            demo.pose(0.0)
            site = mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_SITE, "palm_center")
            pos = demo.data.cam_xpos[demo.camera_id]
            assert np.linalg.norm(demo.data.site_xpos[site] - pos) == pytest.approx(
                distance, abs=0.03)


@pytest.mark.parametrize("grasp", list(GRASPS))
def test_trajectories_smooth_within_limits_and_never_through_the_object(grasp):
    with Demonstrator(grasp, loop=True, speed=1.0) as demo:
        traj, hand = demo.trajectory, demo.hand
        lo, hi = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
        times = np.linspace(0.0, 2 * traj.period, 400)
        h = 1e-4
        for t in times:
            q, qd = traj(t)
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
            numeric = (traj(t + h)[0] - traj(t - h)[0]) / (2 * h)
            np.testing.assert_allclose(qd, numeric, atol=2e-3)
            assert np.max(np.abs(qd)) < 8.0  # rad/s: a calm human grasp
        q0, qd0 = traj(0.0)
        assert np.max(np.abs(qd0)) < 1e-9
        held = demo.grasp.held
        if held is None:
            return
        obj = mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_GEOM, held.name)
        finger_geoms = [g for g in range(demo.model.ngeom)
                        if (mujoco.mj_id2name(demo.model, mujoco.mjtObj.mjOBJ_GEOM, g) or "")
                        .endswith(("_proximal_geom", "_middle_geom", "_distal_geom"))]
        for t in np.linspace(0.0, traj.period, 80):
            demo.pose(t)
            gaps = [mujoco.mj_geomDistance(demo.model, demo.data, g, obj, 0.1, None)
                    for g in finger_geoms]
            assert min(gaps) > -0.0015, (grasp, t, min(gaps))
        hold_t = 2.9  # rest 0.6 s + preshape 0.8 s + closing 1.0 s, then holding
        demo.pose(hold_t)
        touching = {mujoco.mj_id2name(demo.model, mujoco.mjtObj.mjOBJ_GEOM, g).split("_")[0]
                    for g in finger_geoms
                    if mujoco.mj_geomDistance(demo.model, demo.data, g, obj, 0.1, None) < 0.002}
        assert len(touching) >= 2, (grasp, hold_t, touching)
        assert set(demo.grasp.contact_fingers) & touching


def test_no_loop_grasps_once_and_holds():
    with Demonstrator("prehensile", loop=False) as demo:
        q_end, qd_end = demo.trajectory(demo.trajectory.period + 0.2)
        q_late, qd_late = demo.trajectory(100.0)
        np.testing.assert_allclose(q_late, q_end)
        np.testing.assert_allclose(q_late, demo.closed_posture)
        assert not np.any(qd_late)


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="grasp must be one of"):
        Demonstrator("juggle")
    with pytest.raises(ValueError, match="distance"):
        Demonstrator("top", distance=0.2)
    with pytest.raises(ValueError, match="speed"):
        Demonstrator("top", speed=0.0)
    with pytest.raises(ValueError, match="drift"):
        Demonstrator("top", drift=-1.0)


def test_grasp_names_are_hand_grasps_with_the_old_alias():
    from hand_sim.grasp_trajectories import SPHERE_RADIUS, grasp_by_name
    for name in ("open", "power", "precision", "pinch", "cylindrical", "top", "lateral"):
        assert grasp_by_name(name).name == name
    assert grasp_by_name("prehensile") is GRASPS["power"]
    # seed 004: both sphere grasps close on the 2.75 cm sphere
    assert GRASPS["precision"].held.size == (SPHERE_RADIUS,) == GRASPS["power"].held.size
    with pytest.raises(ValueError, match="prehensile"):
        grasp_by_name("fist")


def test_cylindrical_thumb_swings_round_the_bottle_and_closes_on_it():
    """The thumb opposes and wraps onto the bottle (it used to touch the bottle at rest
    and stay there): it moves well over the grasp, and ends on the bottle's surface."""
    with Demonstrator("cylindrical", loop=False) as demo:
        names = demo.hand.joint_names
        idx = [names.index(n) for n in ("thumb_abd", "thumb_mcp", "thumb_ip")]
        q0, _ = demo.trajectory(0.0)
        q1, _ = demo.trajectory(demo.trajectory.period)
        assert q1[idx[0]] - q0[idx[0]] > 0.7  # opposition, rad
        assert q1[idx[1]] + q1[idx[2]] - q0[idx[1]] - q0[idx[2]] > 0.5  # wraps
        demo.pose(demo.trajectory.period)
        bottle = mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_GEOM, "bottle")
        thumb = [mujoco.mj_name2id(demo.model, mujoco.mjtObj.mjOBJ_GEOM, f"thumb_{p}_geom")
                 for p in ("proximal", "distal")]
        gap = min(mujoco.mj_geomDistance(demo.model, demo.data, g, bottle, 0.1, None)
                  for g in thumb)
        assert 0.0 <= gap < 0.002, gap
