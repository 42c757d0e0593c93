from dataclasses import replace

import numpy as np
import pytest

from latte.dataset import Dataset, load_calibration, load_points
from latte.evaluation import heading_error
from latte.frame import prepare_frame
from latte.geometry import Box3D, bev_iou, iou_3d
from latte.labels.kitti import object_to_box, read_label_file
from latte.oneclick import NoObjectError, fit_yaw, one_click
from latte.synthetic import make_scene


def _index(points):
    return prepare_frame(points).index


def _click_near_centre(index, box):
    """The non-ground point nearest a box's centre, as the quality protocol clicks."""
    xyz = index.object_xyz
    return xyz[np.argmin(np.linalg.norm(xyz - np.asarray(box.center), axis=1))]


def test_fit_yaw_recovers_an_l_shape():
    rng = np.random.default_rng(0)
    yaw = 0.4
    c, s = np.cos(yaw), np.sin(yaw)
    # The two faces a sensor at the origin sees of a 4 x 1.8 box centred at (12, 6).
    u = np.concatenate([rng.uniform(-2, 2, 200), np.full(80, -2.0)])
    v = np.concatenate([np.full(200, -0.9), rng.uniform(-0.9, 0.9, 80)])
    xy = np.column_stack([12 + c * u - s * v, 6 + s * u + c * v])
    for criterion in ("closeness", "variance"):
        theta = fit_yaw(xy, criterion=criterion)
        assert min(abs(theta - yaw), abs(theta - yaw + np.pi / 2)) < np.radians(2), criterion


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_objects_get_tight_boxes(seed):
    scene = make_scene(seed)
    index = _index(scene.points)
    ious = {}
    for obj in scene.objects:
        if not obj.is_object or np.count_nonzero(scene.point_ids == obj.id) < 50:
            continue
        result = one_click(index, _click_near_centre(index, obj.box))
        ious.setdefault(obj.label, []).append(bev_iou(result.box, obj.box))
        share = np.isin(result.point_indices, np.flatnonzero(scene.point_ids == obj.id)).mean()
        assert share > 0.9, (obj.label, share)  # the cluster is the object, not its surroundings
    vehicles = ious.get("Car", []) + ious.get("Van", [])
    assert vehicles and np.mean(vehicles) >= 0.7, ious


@pytest.mark.parametrize("seed", [0, 1, 3])
def test_well_seen_cars_match_truth(seed):
    scene = make_scene(seed)
    index = _index(scene.points)
    cars = [o for o in scene.objects if o.label == "Car" and np.count_nonzero(scene.point_ids == o.id) > 400]
    assert cars
    for car in cars:
        box = one_click(index, _click_near_centre(index, car.box)).box
        assert iou_3d(box, car.box) > 0.65
        assert box.size[2] == pytest.approx(car.box.size[2], abs=0.15)


def test_ground_click_is_refused():
    scene = make_scene(0)
    index = _index(scene.points)
    ground_point = scene.points[np.flatnonzero(index.ground)[0], :3]
    with pytest.raises(NoObjectError, match="ground"):
        one_click(index, ground_point)


def test_empty_space_is_refused():
    index = _index(make_scene(0).points)
    with pytest.raises(NoObjectError, match="no point within"):
        one_click(index, np.array([0.0, 0.0, 30.0]))


def test_a_lone_point_is_refused():
    rng = np.random.default_rng(3)
    ground = np.column_stack([rng.uniform(-20, 20, (5000, 2)), np.full(5000, -1.7), np.zeros(5000)])
    lone = np.array([[5.0, 5.0, -0.5, 0.0]])
    index = _index(np.vstack([ground, lone]).astype(np.float32))
    with pytest.raises(NoObjectError, match="no object there"):
        one_click(index, lone[0, :3])


def test_real_pedestrians_run_along_their_bodies_not_an_l_shape(kitti_object):
    """KITTI's two pedestrians (000000: 377 points, striding; 000005: 70 points): their points are a
    body's, off any box's faces, and the box runs along their principal axis (000000's L-shape fit
    was 22 degrees off its heading); a synthetic pedestrian, a box, keeps its L-shape fit."""
    from latte.evaluation import heading_error

    seq = next(iter(Dataset.discover(kitti_object).sequences.values()))
    bev = {}
    for frame_id in ("000000", "000005"):
        ref = seq.frame(frame_id)
        points = load_points(ref.velodyne)
        label = object_to_box(next(o for o in read_label_file(ref.label) if o.type == "Pedestrian"),
                              load_calibration(ref))
        index = _index(points)
        result = one_click(index, _click_near_centre(index, label))
        assert result.shape_class == "Pedestrian"
        bev[frame_id] = bev_iou(result.box, label)
        if frame_id == "000000":
            assert heading_error(result.box.yaw, label.yaw) <= 10, result.box
    assert np.mean(list(bev.values())) >= 0.65, bev
    scene = _scene(("Pedestrian", 8.0, 2.0, 0.5, (0.7, 0.5, 1.75)))  # a box: its points are on two faces
    index = _index(scene.points)
    assert np.count_nonzero(scene.point_ids == 0) >= 60
    box = one_click(index, _click_on(index, scene, 0)).box
    assert heading_error(box.yaw, 0.5) <= 5 or heading_error(box.yaw, 0.5 + np.pi / 2) <= 5, box


@pytest.mark.parametrize("x, y", [(15.6, 7.9), (14.0, 5.6)])
def test_a_pedestrian_whose_legs_a_parked_car_hides_stands_on_the_ground(x, y):
    """Behind a parked car only a pedestrian's head and shoulders show (1.5-1.75 m over the ground):
    the sensor's view under them was blocked by the car, so they are the top of something standing
    on the ground, and that something is a pedestrian (it was boxed as a car, from 0.8 m up)."""
    scene = _scene(("Car", 7.0, 2.8, 0.0, (4.2, 1.75, 1.5)), ("Pedestrian", x, y, 0.3, (0.6, 0.55, 1.75)))
    own = scene.points[scene.point_ids == 1]
    assert own[:, 2].min() - scene.objects[1].box.bottom_z > 1.4  # only the top shows
    index = _index(scene.points)
    result = one_click(index, _click_on(index, scene, 1))
    assert result.shape_class == "Pedestrian"
    assert result.box.bottom_z == pytest.approx(scene.objects[1].box.bottom_z, abs=0.15)
    assert bev_iou(result.box, scene.objects[1].box) >= 0.8
    # Proposed too, and not as a shape that shows only 0.3 m of a person's height (it scored 0.0004)
    from latte.proposals import propose

    person = [p for p in propose(index) if bev_iou(p.box, scene.objects[1].box) >= 0.5]
    assert [p.label for p in person] == ["Pedestrian"] and person[0].score >= 0.3, person


@pytest.mark.parametrize("x", [30.0, 34.0])
def test_a_pedestrian_seen_with_a_few_dozen_points_gets_its_own_footprint(x):
    """A 0.6 x 0.55 m pedestrian seen with 47-59 points (30-34 m) is boxed at the footprint its points
    show, not the 0.8 x 0.6 m prior (BEV 0.66 there before)."""
    scene = _scene(("Pedestrian", x, 3.0, 0.4, (0.6, 0.55, 1.75)))
    index = _index(scene.points)
    assert 30 <= np.count_nonzero(scene.point_ids == 0) < 60
    result = one_click(index, _click_on(index, scene, 0))
    assert result.shape_class == "Pedestrian"
    assert max(result.box.size[:2]) <= 0.65, result.box
    assert bev_iou(result.box, scene.objects[0].box) >= 0.7


def _tuning_frames(kitti_object):
    """The KITTI object frames of the tuning part (the report part is the benches' alone)."""
    from latte.evaluation import split_of

    seq = Dataset.discover(kitti_object).sequence("object-training")
    return [ref for ref in seq.frames if split_of(seq.id, ref.frame_id) == "tuning"]


def test_real_cars_quality(kitti_object):
    """Cars with >= 50 points of the tuning part: BEV and 3D IoU against the KITTI labels, heading,
    and every one a Car.

    All six are at BEV >= 0.75 and head within 15 degrees of their labels (issue 13's bars: 85 %
    and 90 %); 000002's (35 m, seen from behind, a fence 0.5 m beyond its far side) was at 0.46,
    turned 19 degrees, before the fence was told apart from it (`bench/oneclick_quality.py
    --verbose` prints each).
    """
    from latte.evaluation import heading_error

    bev, iou3, classes = [], [], []
    for ref in _tuning_frames(kitti_object):
        points = load_points(ref.velodyne)
        calib = load_calibration(ref)
        index = _index(points)
        for obj in read_label_file(ref.label):
            if obj.type != "Car":
                continue
            box = object_to_box(obj, calib)
            if np.count_nonzero(box.contains(points)) < 50:
                continue
            result = one_click(index, _click_near_centre(index, box))
            bev.append(bev_iou(result.box, box))
            iou3.append(iou_3d(result.box, box))
            classes.append(result.shape_class)
            assert heading_error(result.box.yaw, box.yaw) <= 15, (ref.frame_id, result.box, box)
    assert len(bev) == 6
    assert classes == ["Car"] * 6  # none a Van because its cluster was sparse or merged
    assert np.mean(iou3) >= 0.70
    assert min(bev) >= 0.75, bev
    assert np.mean(bev) >= 0.80


def _scene(*objects):
    """A scene of exactly these ``(label, x, y, yaw, size)`` objects on flat ground."""
    from latte.synthetic import GroundShape, SceneObject, on_ground, render_scene

    ground = GroundShape()
    made = [SceneObject(k, label, on_ground(ground, label, x, y, yaw, size), track_id=k)
            for k, (label, x, y, yaw, size) in enumerate(objects)]
    return render_scene(made, np.random.default_rng(7), ground=ground)


def _click_on(index, scene, k):
    """The point of object ``k`` nearest its box centre."""
    own = scene.points[scene.point_ids == k, :3]
    return own[np.argmin(np.linalg.norm(own - np.asarray(scene.objects[k].box.center), axis=1))]


def test_a_cyclist_whose_bicycle_a_parked_car_hides_is_boxed_around_its_rider():
    """Over a car near the sensor only the rider shows, 0.6 m of the cyclist's 1.8 m and nothing
    below 1.4 m: those points are the middle of the cyclist, not its near end, so the box grows
    both ways.  A truck whose side a car partly hides shows its lower part: its side stands."""
    scene = _scene(("Car", 5.73, 3.68, -2.91, (4.2, 1.75, 1.5)), ("Cyclist", 19.86, 10.46, 0.88, (1.8, 0.6, 1.75)),
                   ("Car", 17.0, -10.3, 0.0, (4.2, 1.75, 1.5)), ("Truck", 30.5, -13.7, 1.25, (9.0, 2.5, 3.2)))
    index = _index(scene.points)
    rider = scene.points[scene.point_ids == 1, :3]
    assert np.ptp(scene.objects[1].box.to_local(rider)[:, 0]) < 0.7  # the rider alone is seen
    cyclist = one_click(index, _click_on(index, scene, 1), label="Cyclist").box
    truth = scene.objects[1].box
    assert bev_iou(cyclist, truth) >= 0.7 and np.hypot(*np.subtract(cyclist.center[:2], truth.center[:2])) <= 0.2
    truck = one_click(index, _click_on(index, scene, 3), label="Truck").box
    assert bev_iou(truck, scene.objects[3].box) >= 0.85


@pytest.mark.parametrize("x,length", [(9.0, 14.0), (20.0, 17.0), (30.0, 9.0)])
def test_trucks_and_buses_are_never_refused_and_keep_their_length(x, length):
    """A bus or a semi-trailer beside the sensor holds tens of thousands of points and its top is
    above the highest beam: it is a Truck box with its own length and the prior's height at least."""
    scene = _scene(("Truck", x, -5.0, 0.05, (length, 2.55, 3.6)))
    index = _index(scene.points)
    truth = scene.objects[0].box
    result = one_click(index, _click_on(index, scene, 0))
    assert result.shape_class == "Truck"
    assert bev_iou(result.box, truth) >= 0.75, result.box
    assert result.box.size[0] == pytest.approx(length, abs=1.0)
    assert result.box.size[2] >= 3.3


def test_a_car_beside_a_pole_is_a_car_not_a_van():
    """The height profile decides van or car: a pole touching a car makes a few cells tall only."""
    scene = _scene(("Car", 12.0, 4.0, 0.0, (4.2, 1.75, 1.5)), ("Pole", 12.5, 5.0, 0.0, (0.2, 0.2, 4.0)))
    index = _index(scene.points)
    result = one_click(index, _click_on(index, scene, 0))
    assert result.shape_class == "Car"
    assert bev_iou(result.box, scene.objects[0].box) >= 0.7


def test_a_click_on_a_kerb_is_refused_with_its_reason():
    scene = _scene(("Car", 15.0, 4.0, 0.0, None), ("Wall", 10.0, -4.0, 0.0, (8.0, 0.4, 0.3)))
    index = _index(scene.points)
    kerb = scene.points[scene.point_ids == 1, :3]
    assert len(kerb) > 20
    with pytest.raises(NoObjectError, match="rises only"):
        one_click(index, kerb[len(kerb) // 2])


def test_a_wall_is_still_refused():
    scene = _scene(("Wall", 10.0, -6.0, 0.0, (40.0, 0.3, 2.5)))
    index = _index(scene.points)
    with pytest.raises(NoObjectError, match="building or vegetation") as refused:
        one_click(index, _click_on(index, scene, 0))
    assert refused.value.oversized


def test_camera_instance_splits_two_touching_cars():
    """Two cars side by side, a hand apart, are one cluster; the camera instance under the click keeps its own."""
    scene = _scene(("Car", 14.0, 0.9, 0.0, (4.2, 1.75, 1.5)), ("Car", 14.0, -0.9, 0.0, (4.2, 1.75, 1.5)))
    index = _index(scene.points)
    click = _click_on(index, scene, 0)
    merged = one_click(index, click)
    assert np.isin(merged.point_indices, np.flatnonzero(scene.point_ids == 1)).any()  # the problem
    keep = scene.point_ids != 1  # the camera sees car 1 as another instance
    result = one_click(index, click, keep=keep)
    assert not np.isin(result.point_indices, np.flatnonzero(scene.point_ids == 1)).any()
    assert bev_iou(result.box, scene.objects[0].box) >= 0.8


def test_raw_reference_frames_dense_traffic(kitti_data):
    """The hand-checked boxes of raw frames 0, 10, 20 (tests/fixtures/raw_reference): no truck is
    refused, most vehicles get a good box, and the proposals find the reference boxes."""
    from latte.evaluation import RAW_REFERENCE, VEHICLES, click_each, matched, reference_frames
    from latte.proposals import propose

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    outcomes, found, total = [], 0, 0
    for frame_id, refs in reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json").items():
        points = load_points(seq.frame(frame_id).velodyne)
        index = _index(points)
        outcomes += click_each(index, points, refs)
        found += len(matched([p.box for p in propose(index)], [b for _, b in refs]))
        total += len(refs)
    vehicles = [r for r in outcomes if r.label in VEHICLES]
    assert total == 28 and len(vehicles) == 28
    assert not [r for r in vehicles if r.label == "Truck" and r.refused], "a truck was refused"
    assert sum(r.bev >= 0.7 for r in vehicles) >= 19  # 20 of 28 today; the target is 80 %
    assert found / total >= 0.85


def test_the_ground_under_an_object_is_the_road_s_not_its_plane_s(kitti_data, kitti_object):
    """A box's bottom stands on the median of the ground points within a tenth of its range (1-3 m):
    the planes, one per quarter of a range ring, miss the road under far traffic (raw frame 20's van
    at 35 m by 0.42 m, which made it 1.57 m tall: a car).  Bottoms against the raw reference's (mean error 0.085 m with
    the planes) and KITTI's labels (0.068 m); where no ground points are near, the plane answers."""
    from latte.evaluation import RAW_REFERENCE, reference_frames

    errors = {"raw": ([], []), "kitti": ([], [])}

    def measure(key, points, boxes):
        index = _index(points)
        for box in boxes:
            if np.count_nonzero(box.contains(points)) < 10:
                continue
            centre = np.asarray(box.center[:2])
            errors[key][0].append(abs(index.ground_under(centre) - box.bottom_z))
            errors[key][1].append(abs(index.ground_model.ground_z(centre[None])[0] - box.bottom_z))

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    for frame_id, refs in reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json").items():
        measure("raw", load_points(seq.frame(frame_id).velodyne), [b for _, b in refs])
    for ref in _tuning_frames(kitti_object):
        calib = load_calibration(ref)
        measure("kitti", load_points(ref.velodyne),
                [object_to_box(o, calib) for o in read_label_file(ref.label) if not o.is_dontcare])
    for key, bound in (("raw", 0.03), ("kitti", 0.055)):
        local, plane = (np.mean(e) for e in errors[key])
        assert len(errors[key][0]) >= 15 and local <= bound and local < plane, (key, local, plane)
    index = _index(make_scene(0).points)
    far = np.array([150.0, 150.0])  # no point within 3 m
    assert index.ground_under(far) == pytest.approx(index.ground_model.ground_z(far[None])[0])


def test_a_roof_beyond_its_rear_window_is_a_car_s_not_a_pedestrian(kitti_data):
    """Raw frame 10's estate car 9.5 m ahead: the point nearest its centre is on its roof, which the
    rear window (glass returns nothing) parts from the rest.  Under the roof the car's own rear hides
    the view, so the roof piece stands on the ground, 1.48 m tall and 0.7 m across: a pedestrian's
    size.  The car around it decides: one car box (it was a pedestrian, BEV 0.05)."""
    from latte.evaluation import RAW_REFERENCE, reference_frames

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    refs = reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json")["0000000010"]
    car = next(b for label, b in refs if label == "Car" and b.size[0] > 4.6)  # the Passat estate
    index = _index(load_points(seq.frame("0000000010").velodyne))
    result = one_click(index, _click_near_centre(index, car))
    assert result.shape_class == "Car" and bev_iou(result.box, car) >= 0.7, result.box


def test_the_traffic_heading_is_the_way_the_vehicles_around_agree_on():
    """Two boxes or more within reach that agree (modulo 180 degrees: 178 and 2 are one way) give their
    way; boxes that disagree (a crossing), one alone or none near give none."""
    from latte.oneclick.config import OneClickConfig
    from latte.oneclick.heading import traffic_heading

    config = OneClickConfig()
    car = lambda x, y, deg: Box3D((x, y, 0.0), (4.0, 1.7, 1.5), np.radians(deg))  # noqa: E731
    at = np.array([20.0, 0.0])
    way = traffic_heading([car(10, 3, 178), car(25, -3, 2), car(30, 3, 181)], at, config)
    assert way is not None and heading_error(way, 0.0) <= 1.5
    assert traffic_heading([car(10, 3, 30)], at, config) is None  # one alone may be turning into a side street
    assert traffic_heading([car(10, 3, 30), car(14, 3, 30)], at, config) == pytest.approx(np.radians(30))
    assert traffic_heading([car(10, 3, 0), car(25, -3, 90)], at, config) is None  # a crossing
    assert heading_error(traffic_heading([car(10, 3, 0), car(25, -3, 15)], at, config), np.radians(7.5)) < 0.1
    assert traffic_heading([car(10, 3, 0), car(25, -3, 30)], at, config) is None  # 15 degrees each way off
    assert traffic_heading([car(80, 3, 0)], at, config) is None  # out of reach
    assert traffic_heading([], at, config) is None


def test_a_car_of_eight_roof_points_runs_the_way_the_traffic_does(kitti_data):
    """Raw frame 20's car 34 m ahead shows 8 roof points over the white car before it: no face to
    read a heading from, it was boxed 89 degrees off.  With the frame's sure vehicle proposals known
    (what "propose all" gives, all but its own), it runs the way they do."""
    from latte.evaluation import RAW_REFERENCE, reference_frames
    from latte.proposals import propose

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    refs = reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json")["0000000020"]
    points = load_points(seq.frame("0000000020").velodyne)
    far = next(b for label, b in refs if label == "Car" and np.count_nonzero(b.contains(points)) < 10)
    index = _index(points)
    known = [p.box for p in propose(index) if p.label in ("Car", "Van", "Truck") and p.score >= 0.5
             and p.points >= index.config.heading_prior_points and bev_iou(p.box, far) == 0]
    assert len(known) >= 5
    click = _click_near_centre(index, far)
    alone = one_click(index, click).box
    assert heading_error(alone.yaw, far.yaw) > 45  # nothing to read it from
    among = one_click(index, click, neighbours=known).box
    assert heading_error(among.yaw, far.yaw) <= 15 and bev_iou(among, far) >= 0.7, among
    # A well-seen car keeps its own heading among them: the prior is for sparse clusters only
    dense = next(b for label, b in refs if label == "Car" and np.count_nonzero(b.contains(points)) > 1000)
    mine = one_click(index, _click_near_centre(index, dense)).box
    turned = [Box3D(b.center, b.size, b.yaw + 0.5) for b in known]
    assert one_click(index, _click_near_centre(index, dense), neighbours=turned).box == mine


@pytest.mark.parametrize("car, person", [((8.0, 3.0, 0.0), (9.0, 4.7)), ((10.0, 4.0, 0.0), (11.0, 5.7)),
                                         ((12.0, 0.0, np.pi / 2), (13.6, 0.0))])
def test_a_pedestrian_just_behind_a_parked_car_is_no_part_of_it(car, person):
    """A pedestrian 1.6-1.8 m behind a parked car shows its top only (from 1.5 m up) and stands on the
    ground, as a roof beyond its car's rear window does; pooled like a sparse view it takes the car in.
    The car goes on no further than the person's points, away from the sensor, where a roof's car
    does: it stays a pedestrian (these three were cars, BEV 0.03-0.05)."""
    scene = _scene(("Car", *car, (4.2, 1.75, 1.5)), ("Pedestrian", *person, 0.3, (0.6, 0.55, 1.75)))
    index = _index(scene.points)
    result = one_click(index, _click_on(index, scene, 1))
    assert result.shape_class == "Pedestrian" and bev_iou(result.box, scene.objects[1].box) >= 0.6, result.box


@pytest.mark.parametrize("x", [35.0, 45.0])
def test_people_keep_their_own_heading_among_traffic(x):
    """A cyclist of 16-25 points riding along x between two cars parked across it: the traffic's way
    (across) is no prior for people, asked for as a cyclist or guessed (it was turned 85-89 degrees
    as a Cyclist, BEV 0.20-0.26)."""
    scene = _scene(("Cyclist", x, 1.0, 0.0, (1.8, 0.6, 1.75)))
    index = _index(scene.points)
    across = [Box3D((x - 5, 8.0, -1.0), (4.2, 1.75, 1.5), np.pi / 2), Box3D((x + 3, -8.0, -1.0), (4.2, 1.75, 1.5),
                                                                          -np.pi / 2)]
    click = _click_on(index, scene, 0)
    for label in ("Cyclist", None):
        alone = one_click(index, click, label=label).box
        assert one_click(index, click, label=label, neighbours=across).box == alone
    assert heading_error(one_click(index, click, label="Cyclist", neighbours=across).box.yaw, 0.0) <= 15


def test_a_person_shaped_post_taller_than_people_are_is_no_sure_pedestrian():
    """People's heights vary little: a 0.6 x 0.55 m thing 2.2 m tall (a post, a tree trunk; KITTI 000006's
    trunk scored 0.63 as a pedestrian) is proposed as one with a rules' score under 0.5, a 1.75 m
    pedestrian beside it over 0.5.  (The rules alone: what the real frames taught says few pedestrian
    shapes there were people, and scores both lower; see test_proposal_scorer.)"""
    from latte.proposals import propose
    from latte.proposals.config import DEFAULT_PROPOSALS

    scene = _scene(("Pedestrian", 12.0, 3.0, 0.3, (0.6, 0.55, 1.75)), ("Pedestrian", 12.0, -3.0, 0.3, (0.6, 0.55, 2.2)))
    proposals = propose(_index(scene.points), config=replace(DEFAULT_PROPOSALS, learned_score=False))
    score = {k: max((p.score for p in proposals if p.label == "Pedestrian"
                     and bev_iou(p.box, scene.objects[k].box) > 0.5), default=0.0) for k in (0, 1)}
    assert score[0] >= 0.5 > score[1] > 0.0, score


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_piece_the_grid_cut_off_a_vehicle_is_no_proposal_of_its_own(seed):
    """Near vehicles (300 points or more) get one proposal each: a piece of one that the bird's-eye
    grid cut off (27-81 points: a roof beyond a window's gap; seed 2's was a sure pedestrian, 0.57)
    lies in the bigger group's box and proposes nothing (seeds 0-2 had one each)."""
    from latte.proposals import propose

    scene = make_scene(seed)
    proposals = propose(_index(scene.points))
    for obj in scene.objects:
        if obj.label in ("Car", "Van", "Truck") and np.count_nonzero(scene.point_ids == obj.id) >= 300:
            touching = [p for p in proposals if bev_iou(p.box, obj.box) > 0]
            assert len(touching) == 1 and bev_iou(touching[0].box, obj.box) >= 0.8, (obj.label, touching)


def test_a_long_tall_group_is_a_truck_only_as_wide_as_trucks_are():
    """With no class from its fit, a group 6-18 m long and 2.2 m tall is a truck when it is seen at
    most 3.2 m wide (side-on a truck shows little of its width); a block 4.5 m wide is none."""
    from latte.proposals import ProposalConfig
    from latte.proposals.scoring import shape_class

    box = Box3D((20.0, 0.0, 0.0), (9.0, 2.5, 3.2), 0.0)
    for width, expected in ((0.3, "Truck"), (2.5, "Truck"), (4.5, None)):
        corners = np.array([[x, y, z] for x in (15.5, 24.5) for y in (-width / 2, width / 2) for z in (-1.6, 1.6)])
        assert shape_class(corners, box, None, ProposalConfig()) == expected, width


def test_a_tanker_s_round_tank_is_a_sure_truck_proposal(kitti_data):
    """Raw frame 20's tanker beside the sensor: its round tank keeps the points off the box's faces
    (it scored 0 as hollow as a bush), but the tank is as smooth as a vehicle's panels."""
    from latte.evaluation import RAW_REFERENCE, reference_frames
    from latte.proposals import propose

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    refs = reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json")["0000000020"]
    tanker = max((b for label, b in refs if label == "Truck"), key=lambda b: b.size[0])
    assert tanker.size[0] > 12
    proposals = propose(_index(load_points(seq.frame("0000000020").velodyne)))
    best = max(proposals, key=lambda p: bev_iou(p.box, tanker))
    assert best.label == "Truck" and bev_iou(best.box, tanker) >= 0.7 and best.score >= 0.5, best


@pytest.mark.parametrize("frame_id", ["0000000000", "0000000010", "0000000020"])
def test_a_tanker_beside_the_sensor_is_proposed_though_its_top_is_cut(kitti_data, frame_id):
    """Raw frames 0 and 10: the tanker 2.6 m beside the sensor shows 2 m of its 3.9 (the highest beam
    passes over it) and 36 stray points make its group 3.7 m wide: it proposed nothing.  A top cut by
    the highest beam counts as a truck's height, and its width is its body's (the outermost 0.5 % of
    the points at each side left out), for the test and for its box (frame 20's was 3.0 m wide,
    BEV 0.74)."""
    from latte.evaluation import RAW_REFERENCE, reference_frames
    from latte.proposals import propose

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    refs = reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json")[frame_id]
    tanker = max((b for label, b in refs if label == "Truck"), key=lambda b: b.size[0])
    proposals = propose(_index(load_points(seq.frame(frame_id).velodyne)))
    best = max(proposals, key=lambda p: bev_iou(p.box, tanker))
    assert best.label == "Truck" and bev_iou(best.box, tanker) >= 0.85 and best.score >= 0.5, best
    assert best.box.size[1] <= 2.7, best  # the tanker is 2.55 m wide


def test_a_tractor_and_its_trailer_are_one_truck_and_a_car_behind_is_not():
    """A semi-trailer falls apart at the gap behind its cab; the parts in line join into one Truck box.
    A car parked in line behind it, as near, is too low to be part of it."""
    scene = _scene(("Truck", 13.9, -5.0, 0.0, (10.0, 2.55, 3.6)),  # the trailer, 8.9-18.9 m
                   ("Truck", 7.4, -5.0, 0.0, (2.2, 2.5, 3.0)),  # the cab, 6.3-8.5 m: a 0.4 m gap
                   ("Car", 21.1, -5.0, 0.0, (3.9, 1.7, 1.5)))  # 19.15-23.05 m: 0.25 m behind
    index = _index(scene.points)
    whole = Box3D((12.6, -5.0, scene.objects[0].box.center[2]), (12.6, 2.55, 3.6), 0.0)
    result = one_click(index, _click_on(index, scene, 0))
    assert result.shape_class == "Truck"
    assert result.box.size[0] == pytest.approx(12.6, abs=0.8), result.box
    assert bev_iou(result.box, whole) >= 0.75, result.box
    assert not np.isin(result.point_indices, np.flatnonzero(scene.point_ids == 2)).any()  # not the car


def test_a_pedestrian_seen_face_on_gets_the_prior_depth_not_the_least_side():
    """Dense points of a person seen squarely show their width, not their depth: the side the points
    barely span takes the prior's width (0.6 m), the other keeps its own (no less than 0.45 m)."""
    from latte.oneclick.boxfit import fit_box
    from latte.oneclick.config import DEFAULT_CONFIG

    rng = np.random.default_rng(3)
    n = 150
    face = np.c_[rng.normal(12.0, 0.01, n), rng.uniform(-0.25, 0.25, n), rng.uniform(-1.7, 0.0, n)]  # 0.5 wide
    box, shape = fit_box(face, -1.73, DEFAULT_CONFIG, label="Pedestrian")
    assert shape == "Pedestrian"
    sides = sorted(box.size[:2])
    assert sides[0] == pytest.approx(0.5, abs=0.03) and sides[1] == pytest.approx(0.6, abs=0.01), box
    assert box.center[0] > 12.0 + 0.2  # grown away from the sensor, behind the face seen


def test_a_car_seen_side_on_grows_towards_the_end_something_nearer_hides():
    """A car side-on at 30 m whose near end a post at 15 m hides: the sensor sees through where its
    far end would go on (the ground behind it), not where its near end is hidden, so the box grows
    towards the hidden end, not away from the sensor."""
    scene = _scene(("Car", 30.0, 2.0, np.pi / 2, (4.2, 1.75, 1.5)), ("Wall", 15.0, 0.15, 0.0, (0.3, 1.0, 2.2)))
    index = _index(scene.points)
    own = scene.points[scene.point_ids == 0, :3]
    truth = scene.objects[0].box
    assert own[:, 1].min() > truth.center[1] - 1.6  # the post hides the car's near end...
    result = one_click(index, _click_on(index, scene, 0), label="Car")
    assert result.box.size[0] == pytest.approx(3.9)  # ...so the prior completes it...
    assert abs(result.box.center[1] - truth.center[1]) <= 0.3, result.box  # ...at the hidden end
    assert bev_iou(result.box, truth) >= 0.7


def test_a_car_seen_obliquely_grows_towards_its_hidden_end_not_where_the_sensor_saw_through():
    """A car at 31 m seen three quarters on whose near end a truck hides: both ends the box may add
    are mostly hidden, but rays went through where its far end would go on and none where its
    near end is: the box grows at the hidden near end (it grew away from the sensor, 1.9 m off)."""
    scene = _scene(("Car", 29.47, -9.54, 2.198, (4.2, 1.75, 1.5)), ("Truck", 24.04, -4.57, 0.247, (9.0, 2.5, 3.2)))
    index = _index(scene.points)
    truth = scene.objects[0].box
    seen = truth.to_local(scene.points[scene.point_ids == 0, :3])
    assert np.ptp(seen[:, 0]) < 2.5 and seen[:, 0].max() < 0.5  # the truck hides its near half
    result = one_click(index, _click_on(index, scene, 0), label="Car")
    assert np.hypot(*np.subtract(result.box.center[:2], truth.center[:2])) <= 0.3, result.box
    assert bev_iou(result.box, truth) >= 0.7


def _car_side_and_rear(rng, mirrors: int, bulge: int = 0):
    """The points a sensor at the origin sees of a 4.2 x 1.75 m car at (12, 3), heading along x,
    on ground 1.73 m below: its near side (y = 2.125) and its rear (x = 9.9), 0.2-1.45 m up;
    ``mirrors`` points 0.18 m out of the side at 0.9-1.1 m over the ground near the front
    (the side mirror), and ``bulge`` points 0.18 m out all along the side at 0.8-1.2 m (the
    mirror's height: a side standing out over its length is the body there)."""
    n = 300
    side = np.c_[rng.uniform(9.9, 14.1, n), rng.normal(2.125, 0.01, n), rng.uniform(-1.53, -0.28, n)]
    rear = np.c_[rng.normal(9.9, 0.01, 120), rng.uniform(2.125, 3.875, 120), rng.uniform(-1.53, -0.28, 120)]
    mirror = np.c_[rng.uniform(12.9, 13.1, mirrors), np.full(mirrors, 2.125 - 0.18), rng.uniform(-0.83, -0.63, mirrors)]
    out = np.c_[rng.uniform(9.9, 14.1, bulge), np.full(bulge, 2.125 - 0.18), rng.uniform(-0.93, -0.53, bulge)]
    return np.vstack([side, rear, mirror, out])


def _car_and_fence(x, y, yaw, gap, height=1.8):
    """A car at (x, y) heading ``yaw``, and a 14 m fence 0.1 m thick and ``height`` tall running along
    it ``gap`` m beyond its far side (from the sensor at the origin), 2 m further ahead."""
    offset = np.sign(y) * (1.75 / 2 + gap + 0.05)
    fx, fy = x + 2 * np.cos(yaw) - offset * np.sin(yaw), y + 2 * np.sin(yaw) + offset * np.cos(yaw)
    return _scene(("Car", x, y, yaw, (4.2, 1.75, 1.5)), ("Wall", fx, fy, yaw, (14.0, 0.1, height)))


@pytest.mark.parametrize("x, y, yaw, gap", [(18.0, -5.0, 0.0, 0.3), (24.0, -3.0, 0.3, 0.3), (30.0, 5.0, 0.0, 0.5)])
def test_a_fence_just_beyond_a_car_is_not_part_of_its_box(x, y, yaw, gap):
    """A fence 0.3-0.5 m beyond a car's far side joins its cluster (the car became a 14 m box, BEV
    0.2, before the fence was told apart): its straight run, with the car between it and the
    sensor and free space between them, is a backdrop and stays out of the car's box.  A click on
    the fence itself is not turned into the car: it gets the fence (and the car merged with it,
    as before)."""
    scene = _car_and_fence(x, y, yaw, gap)
    index = _index(scene.points)
    result = one_click(index, _click_on(index, scene, 0))
    assert not np.isin(result.point_indices, np.flatnonzero(scene.point_ids == 1)).any()
    assert result.shape_class == "Car"
    assert bev_iou(result.box, scene.objects[0].box) >= 0.85, result.box
    fence = one_click(index, _click_on(index, scene, 1))
    assert np.isin(np.flatnonzero(scene.point_ids == 1), fence.point_indices).mean() > 0.5
    assert bev_iou(fence.box, scene.objects[0].box) < 0.5


@pytest.mark.parametrize("x, y, yaw, gap", [(18.0, -5.0, 0.0, 0.3), (24.0, -3.0, 0.3, 0.3), (30.0, 5.0, 0.0, 0.5),
                                          (35.0, 4.0, 0.0, 0.5)])
def test_a_car_with_a_fence_just_beyond_it_is_a_sure_proposal(x, y, yaw, gap):
    """Proposals: a fence 0.3 m beyond a car's far side joins the car's group of grid cells (a 10.8 m
    group, proposed as nothing like the car), and one 0.5 m beyond stands in the free-space band
    around the car's box (its score was 0): the fence is a backdrop, split off the group and not
    counted in the band."""
    from latte.proposals import propose

    scene = _car_and_fence(x, y, yaw, gap)
    proposals = propose(_index(scene.points))
    car = [p for p in proposals if bev_iou(p.box, scene.objects[0].box) >= 0.85]
    assert len(car) == 1 and car[0].label == "Car" and car[0].score >= 0.5, proposals


def test_far_pieces_of_one_car_are_one_group_and_what_is_not_one_car_is_not():
    """At 35 m a car's bumper and its boot lid are 0.4 m apart along the line of sight (the beams
    spread in elevation): the 0.25 m grid parts them, the join makes them one, also where the
    azimuth wraps round between them (and ahead of the sensor as behind it).  Two 3 m pieces of a
    wall 0.4 m apart in line stay two (together they are longer than a van), and so do a car's side
    and a fence 0.45 m beside it (across the line of sight the scan is dense)."""
    from latte.proposals import ProposalConfig
    from latte.proposals.grouping import grid_groups, joined

    rng = np.random.default_rng(5)

    def patch(x0, x1, y0, y1, n=30):
        return np.c_[rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)]

    config = ProposalConfig()
    bumper, boot = patch(33.0, 33.1, -0.8, 0.8), patch(33.5, 33.9, -0.7, 0.7)
    across = (patch(30.0, 30.1, 0.01, 0.2), patch(30.5, 30.6, -0.2, -0.01))  # either side of the +x axis
    for pieces, expected in (((bumper, boot), 1), (across, 1), ((-across[0], -across[1]), 1),
                             ((patch(33.0, 36.0, -0.1, 0.0, 120), patch(36.4, 39.4, -0.1, 0.0, 120)), 2),
                             ((patch(33.0, 37.0, -0.7, -0.65, 200), patch(33.0, 37.0, -0.2, -0.15, 200)), 2)):
        xy = np.vstack(pieces)
        groups = grid_groups(xy, config.cell)
        assert groups.max() + 1 == len(pieces)  # the grid parts them all
        assert joined(xy, groups, config).max() + 1 == expected


def test_a_far_car_whose_beams_came_apart_is_proposed_and_clutter_is_left_out(kitti_object):
    """Object frame 000002's car at 35 m (seen from behind, a fence 0.5 m beyond its side) was two
    22-point groups, its bumper and its boot lid, and its proposal scored 0 (the bumper and the fence
    crowded its free-space band); joined and with the fence a backdrop, it is found.  Proposals the
    rules score under ``min_score`` are left out (bushes, kerb stones, pieces of walls: 13 of 000002's
    30), and with the learned score those it scores under the learned floor."""
    from latte.proposals import ProposalConfig, propose
    from latte.proposals.learned import load_scorer

    ref = next(iter(Dataset.discover(kitti_object).sequences.values())).frame("000002")
    calib = load_calibration(ref)
    car = [object_to_box(o, calib) for o in read_label_file(ref.label) if o.type == "Car"][0]
    assert 30 < np.hypot(*car.center[:2]) < 40
    index = _index(load_points(ref.velodyne))
    proposals = propose(index)
    best = max(proposals, key=lambda p: bev_iou(p.box, car))
    assert best.label == "Car" and bev_iou(best.box, car) >= 0.7 and best.score >= 0.3, best
    assert min(p.score for p in proposals) >= max(ProposalConfig().min_score, load_scorer().floor)
    rules = propose(index, config=ProposalConfig(learned_score=False))
    assert min(p.score for p in rules) >= ProposalConfig().min_score
    assert len(propose(index, config=ProposalConfig(min_score=0.0, learned_score=False))) >= len(rules) + 10
    assert len(proposals) <= len(rules)


@pytest.mark.parametrize("frame_id", ["000002", "000004"])
def test_far_cars_whose_roofs_fell_between_beams_are_sure_proposals(kitti_object, frame_id):
    """At 35-42 m the beams are 0.2 m apart: a car seen from behind shows its points 0.2-1.0 m up,
    its roof between beams.  The height its points show is short of the car's by a beam gap on
    average (half at the top, half at the feet), so the shape score counts that (000002's car
    scored 0.35, 000004's 0.25, both drawn dim)."""
    from latte.proposals import propose

    ref = next(iter(Dataset.discover(kitti_object).sequences.values())).frame(frame_id)
    calib = load_calibration(ref)
    cars = [object_to_box(o, calib) for o in read_label_file(ref.label) if o.type == "Car"]
    car = min((c for c in cars if 34 < np.hypot(*c.center[:2]) < 43), key=lambda c: np.hypot(*c.center[:2]))
    best = max(propose(_index(load_points(ref.velodyne))), key=lambda p: bev_iou(p.box, car))
    assert best.label == "Car" and bev_iou(best.box, car) >= 0.7 and best.score >= 0.5, best


def test_a_backdrop_is_not_an_object_s_own_faces():
    """What makes a backdrop: the chord across the far ends of a car's two faces (the rest of the
    car on the sensor's side of it too, but its faces running on into it) is none, nor is a car's
    side in a row of parked cars; a fence with free space before it is one, and its cut runs
    through that space."""
    from latte.oneclick.backdrop import backdrop_line
    from latte.oneclick.config import DEFAULT_CONFIG

    rng = np.random.default_rng(3)
    side = np.c_[rng.uniform(9.9, 14.1, 200), rng.normal(2.125, 0.01, 200)]  # an L, seen from the origin
    rear = np.c_[rng.normal(9.9, 0.01, 80), rng.uniform(2.125, 3.875, 80)]
    car = np.vstack([side, rear])
    assert backdrop_line(car, car[0], DEFAULT_CONFIG) is None
    row = np.vstack([car, side + [4.6, 0.0], side - [4.6, 0.0]])  # the neighbours' sides in line
    assert backdrop_line(row, car[0], DEFAULT_CONFIG) is None
    fence = np.c_[rng.uniform(7.0, 17.0, 150), rng.normal(4.4, 0.02, 150)]  # 0.5 m beyond the far side
    line = backdrop_line(np.vstack([car, fence]), car[0], DEFAULT_CONFIG)
    assert line is not None
    normal, cut = line
    assert abs(normal[1]) == pytest.approx(1.0, abs=0.01)
    assert 3.875 < cut * np.sign(normal[1]) < 4.4 - 0.08
    assert backdrop_line(np.vstack([car, fence]), fence[0], DEFAULT_CONFIG) is None  # a click on the fence


def test_a_car_s_side_mirror_is_left_out_of_its_width_as_kitti_s_boxes_leave_it():
    """A few points standing out of a car's side at mirror height do not widen its box (KITTI's
    boxes leave mirrors out: 000003's car was 1.99 m wide with them, 1.74 without, its label 1.73);
    a side that stands out over its length at the body's height does (it is the body)."""
    from latte.oneclick.boxfit import fit_box
    from latte.oneclick.config import DEFAULT_CONFIG

    rng = np.random.default_rng(11)
    for mirrors, bulge, width in ((0, 0, 1.75), (8, 0, 1.75), (8, 60, 1.93)):
        # The heading is held (the mirror tilts an L-shape fit of so few side points a little).
        points = _car_side_and_rear(rng, mirrors, bulge)
        box, shape = fit_box(points, -1.73, DEFAULT_CONFIG, label="Car", near_yaw=(0.0, 0.01))
        assert shape == "Car"
        assert box.size[1] == pytest.approx(width, abs=0.04), (mirrors, bulge, box)
        assert box.center[1] + box.size[1] / 2 == pytest.approx(points[:, 1].max(), abs=0.01)  # the far side stays


def test_a_real_car_s_mirrors_are_left_out_of_its_width(kitti_object):
    seq = next(iter(Dataset.discover(kitti_object).sequences.values()))
    ref = seq.frame("000003")
    points = load_points(ref.velodyne)
    label = object_to_box(next(o for o in read_label_file(ref.label) if o.type == "Car"), load_calibration(ref))
    index = _index(points)
    box = one_click(index, _click_near_centre(index, label)).box
    assert box.size[1] <= label.size[1] + 0.05 and bev_iou(box, label) >= 0.88, box


def test_a_van_with_a_long_bonnet_is_a_van_and_a_car_beside_a_pole_is_not():
    """Seen wider than cars are and as tall as a van, a vehicle is a van even where most of its
    cells are lower (its bonnet); a car's cells are lower still, whatever a pole beside it adds."""
    from latte.oneclick.shape import guess_shape_class

    assert guess_shape_class(3.15, 1.99, 1.96, body=1.62) == "Van"  # a van from behind, three quarters on
    assert guess_shape_class(3.8, 1.75, 1.96, body=1.62) == "Car"  # as tall, but a car's width
    assert guess_shape_class(4.0, 1.95, 3.5, body=1.3) == "Car"  # a pole beside a car
    assert guess_shape_class(4.5, 1.8, 1.95, body=1.9) == "Van"  # tall over most of it


def test_a_light_truck_s_cab_and_cargo_body_make_it_a_truck_boxed_as_seen():
    """A 5.5 m truck with a cab and a cargo body apart (only the chassis between them) is a
    Truck boxed at its own size; a van of the same length, whose roof runs on, stays a Van."""
    from latte.oneclick.shape import cab_and_body

    along = np.repeat(np.arange(0.0, 5.5, 0.1), 3)
    rise = np.where((along > 1.5) & (along < 2.0), 1.0, 2.3)  # the gap between cab and body
    assert cab_and_body(along, rise)
    assert not cab_and_body(along, np.full(len(along), 2.3))  # a van's roof
    assert not cab_and_body(along, np.where(along < 1.5, 1.0, np.where(along < 4.0, 1.5, 1.0)))  # a car

    scene = _scene(("Truck", 8.0, -9.0, 0.0, (1.5, 2.3, 2.3)),  # the cab
                   ("Truck", 4.99, -9.0, 0.0, (3.5, 2.3, 2.4)),  # the cargo body, 0.5 m behind it
                   ("Truck", 6.0, -9.0, 0.0, (5.5, 2.0, 1.0)),  # the chassis and wheels under both
                   ("Van", 6.0, 9.0, 0.0, (5.5, 2.0, 2.1)))
    index = _index(scene.points)
    truck = Box3D((6.0, -9.0, -0.53), (5.5, 2.3, 2.4), 0.0)
    result = one_click(index, _click_on(index, scene, 1))
    assert result.shape_class == "Truck"
    assert bev_iou(result.box, truck) >= 0.8, result.box
    assert abs(result.box.size[0] - 5.5) < 0.3 and result.box.size[2] < 2.8, result.box
    van = one_click(index, _click_on(index, scene, 3))
    assert van.shape_class == "Van", van.box


@pytest.mark.parametrize("x", [15.0, 35.0])
def test_a_van_seen_squarely_from_behind_is_a_van_and_a_cyclist_a_cyclist(x):
    """A van's rear, seen squarely, is as wide as a cyclist is long and as thin: it is tall and low
    all across, where a cyclist's rider is over the middle of the bicycle only.  A sign board on
    a post has those extents too and is no class at all."""
    from latte.oneclick.shape import guess_shape_class

    scene = _scene(("Van", x, 0.0, 0.0, (5.0, 2.0, 2.1)), ("Cyclist", x, 6.0, 0.0, (1.8, 0.6, 1.75)))
    index = _index(scene.points)
    van = one_click(index, _click_on(index, scene, 0))
    assert van.shape_class == "Van" and bev_iou(van.box, scene.objects[0].box) >= 0.85, van.box
    cyclist = one_click(index, _click_on(index, scene, 1))
    assert cyclist.shape_class == "Cyclist" and bev_iou(cyclist.box, scene.objects[1].box) >= 0.7, cyclist.box
    assert guess_shape_class(1.8, 0.3, 2.7, body=2.6, profile=(1.0, 0.1)) is None  # a sign board
    assert guess_shape_class(1.8, 0.3, 2.0, body=2.0, profile=(1.0, 1.0)) == "Van"  # a van's rear
    assert guess_shape_class(1.8, 0.5, 1.75, body=1.1, profile=(0.35, 1.0)) == "Cyclist"


def test_a_vehicle_faces_the_end_its_cabin_is_not_at():
    """A car's roof stands behind its bonnet: the box faces the lower end, whichever way the fit's axis
    points; with too few points to tell, the ego road's traffic side decides."""
    import math

    from latte.oneclick.config import OneClickConfig
    from latte.oneclick.heading import facing

    rng = np.random.default_rng(3)
    along = rng.uniform(-2.0, 2.0, 400)
    across = rng.uniform(-0.8, 0.8, 400)
    height = np.where(along < 0.6, 1.45, 0.9) + rng.normal(0, 0.02, 400)  # bonnet ahead (+along), cabin behind
    config = OneClickConfig()
    for true_yaw in (0.3, 2.5, -1.2):
        c, s = math.cos(true_yaw), math.sin(true_yaw)
        xyz = np.column_stack([10 + along * c - across * s, 5 + along * s + across * c, height - 1.7])
        for fitted in (true_yaw, true_yaw + math.pi):  # the fit's axis either way
            box, why = facing(Box3D((10.0, 5.0, -1.0), (4.0, 1.6, 1.5), fitted), xyz, config)
            assert why == "shape" and abs(math.remainder(box.yaw - true_yaw, 2 * math.pi)) < 1e-9
    few = np.zeros((5, 3))
    ahead, why = facing(Box3D((20.0, -1.0, -1.0), (4.0, 1.6, 1.5), math.pi - 0.05), few, config)
    assert why == "road" and abs(ahead.yaw) < 0.1  # in our lane: goes the way we look
    coming, _ = facing(Box3D((20.0, 5.0, -1.0), (4.0, 1.6, 1.5), 0.05), few, config)
    assert abs(abs(coming.yaw) - math.pi) < 0.1  # over the middle of the road: comes towards us
    crossing, why = facing(Box3D((20.0, 5.0, -1.0), (4.0, 1.6, 1.5), 1.5), few, config)
    assert why == "unknown" and crossing.yaw == 1.5


def test_one_click_and_proposals_face_the_raw_references_vehicles_their_way(kitti_data):
    """The raw drive's reference vehicles all drive ahead of the sensor (yaw about 0): half the boxes
    faced backwards (the fit's heading was only an axis).  Tuning part."""
    from latte.evaluation import RAW_REFERENCE, VEHICLES, click_each, facing_error, reference_frames
    from latte.proposals import propose

    seq = Dataset.discover(kitti_data).sequences["2011_09_26_drive_unknown_sync"]
    clicked, proposed = [], []
    for frame_id, refs in reference_frames(RAW_REFERENCE / "2011_09_26_drive_unknown_sync.json").items():
        points = load_points(seq.frame(frame_id).velodyne)
        index = _index(points)
        clicked += [r.facing for r in click_each(index, points, refs) if r.label in VEHICLES and r.bev >= 0.5]
        proposals = propose(index)
        for _, box in refs:
            near = [p for p in proposals if bev_iou(p.box, box) >= 0.5]
            if near:
                proposed.append(facing_error(max(near, key=lambda p: bev_iou(p.box, box)).box.yaw, box.yaw))
    assert len(clicked) >= 20 and len(proposed) >= 20
    assert max(clicked) <= 30 and max(proposed) <= 30, (clicked, proposed)


def test_a_shape_hanging_over_the_ground_is_no_proposal(kitti_data):
    """Objects stand on the ground: on Argoverse's first sweep (the tuning part) a tree's canopy 22 m
    to the right, its lowest points 1.3 m over the ground it shows under it, was a sure car (0.82).
    With nothing nearer hiding what is under it, such a shape is no proposal; the parked cars are.
    (On the seed's ground, unchecked, whose plane there lay on the canopy's lower edge: on the default
    ground the canopy's points join what stands under them, two tall vans scored 0.14 and 0.15.)"""
    from latte.ground import GroundConfig
    from latte.oneclick.boxfit import stood_on_ground
    from latte.proposals import ProposalConfig, propose

    seq = Dataset.discover(kitti_data).sequences["argoverse-training"]
    index = prepare_frame(load_points(seq.frame("000000").velodyne), replace(GroundConfig(), lowest_points=0)).index
    canopy = Box3D((-0.84, -21.97, 2.97), (3.9, 1.6, 1.63), 0.0)

    def hanging(p):
        inside = index.object_xyz[p.box.contains(index.object_xyz)]
        return not stood_on_ground(inside, p.box, index.config) and \
            p.box.bottom_z - index.ground_under(np.asarray(p.box.center[:2])) > 1.0

    without = propose(index, config=replace(ProposalConfig(), max_float=float("inf")))
    assert any(bev_iou(p.box, canopy) >= 0.5 and p.score >= 0.5 and hanging(p) for p in without)  # it was
    proposals = propose(index)
    assert not any(hanging(p) for p in proposals if p.source == "shape")
    assert not any(bev_iou(p.box, canopy) > 0.1 for p in proposals)
    assert sum(p.label == "Car" and p.score >= 0.5 for p in proposals) >= 4  # the cars parked left of the road
