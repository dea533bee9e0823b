"""Perception configuration. Every default here is the embedded default of the service."""

from __future__ import annotations

import msgspec


class ColourClass(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """One palette class: its nominal colour and the HSV window a pixel must fall in.

    Hue and saturation do not change when the light dims (brightness scales), so the
    windows are on hue and saturation; ``v_min`` only rejects pixels too dark to carry hue.
    OpenCV units: hue 0..179 (degrees / 2), saturation and value 0..255.
    """

    rgb: list[int]  # nominal colour, 0..255 (documentation and the hue centre)
    hue_tol: int = 7  # +- OpenCV hue units around the hue of ``rgb``
    s_min: int = 120  # minimum saturation
    s_max: int = 255  # maximum saturation
    v_min: int = 12  # minimum value (darker pixels carry no reliable hue)
    min_pixels: int = 12  # smaller blobs are noise
    min_area: float = 0.0002  # m^2, smallest footprint of this class (size test)
    max_area: float = 1.0  # m^2, largest footprint of this class (size test)
    flat: bool = False  # a flat area on the table (height above the table must be small)
    max_height: float = 1.0  # m above the support: higher blobs are not this class (robot parts)
    min_height: float = 0.0  # m above the support: lower blobs are not this class (depth support)
    graspable: bool = False  # a candidate for attention and for grasping
    footprint: float = 0.0  # m^2, top face of one object; a blob with k >= 2 times it is split
    # into k (touching objects of one colour); 0: never split
    single: bool = False  # one instance at most: all its components are one object (an arm
    # reaching over an area cuts it in two in the image)


def _palette() -> dict[str, ColourClass]:
    return {
        "green_brick": ColourClass(
            rgb=[30, 160, 60], s_min=150, graspable=True, max_height=0.5, min_height=0.015, max_area=0.012,
            footprint=0.0016,
        ),
        "orange_brick": ColourClass(
            rgb=[240, 130, 20], s_min=200, graspable=True, max_height=0.5, min_height=0.015, max_area=0.012,
            footprint=0.0016,
        ),
        "button": ColourClass(
            rgb=[230, 220, 40], hue_tol=6, s_min=150, max_height=0.15, min_height=0.015, max_area=0.02
        ),
        "box": ColourClass(
            rgb=[120, 60, 160], s_min=110, s_max=200, max_height=0.5, min_height=0.015, max_area=0.05
        ),
        "storage_area": ColourClass(
            rgb=[200, 30, 30], s_min=160, flat=True, max_height=0.012, min_pixels=40, min_area=0.002,
            single=True,
        ),
        "assembly_area": ColourClass(
            rgb=[40, 80, 200], s_min=150, flat=True, max_height=0.012, min_pixels=40, min_area=0.002,
            single=True,
        ),
        "basket": ColourClass(
            rgb=[130, 90, 50], s_min=110, s_max=195, max_height=0.08, min_pixels=40, min_area=0.008,
            single=True,
        ),
    }


class ObjectsConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    classes: dict[str, ColourClass] = msgspec.field(default_factory=_palette)
    table_rgb: list[int] = msgspec.field(default_factory=lambda: [190, 190, 185])
    table_s_max: int = 40  # pixels below this saturation (and bright enough) are table/background
    table_z: float = -0.18  # m, fallback table height in base frame when depth gives none
    brick_height: float = 0.04  # m, height of one brick (assembled piece: two)
    height_tol: float = 0.015  # m, tolerance on heights (assembled piece, flat areas)
    assembled_xy_tol: float = 0.025  # m, orange over green: centres closer than this
    region_smooth: int = 5  # px box filter before segmenting the table, areas and the basket
    # (0/1: none): large surfaces average out camera noise; bricks are segmented unfiltered
    open_kernel: int = 3  # morphological opening kernel (px, 0: none) before components: removes
    # isolated pixels of a class (camera noise in dim light) so they form no object
    top_band: float = 0.01  # m, pixels within this of the blob's top give its position
    ground_margin: int = 6  # px around a blob where the support height is measured
    support_max: float = 0.1  # m above the table: higher background/area pixels support nothing


class TrackingConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    gate: float = 0.08  # m, max distance between a track and a detection of the same class
    max_missed: int = 3  # frames a track survives without a detection


class AttentionConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    # nearest_graspable: the graspable object nearest to the primary gripper tip;
    # nearest: any non-area object nearest to the tip; salient: the most novel track
    # (youngest, then moved most), ties broken by distance.
    rule: str = "nearest_graspable"
    hysteresis: float = 0.02  # m, a new focus must be this much nearer than the current one
    exclude_held: bool = True  # the object in the gripper is not the focus


class HumansConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    dictionary: str = "DICT_4X4_50"
    roles: dict[str, str] = msgspec.field(
        default_factory=lambda: {"1": "verifier", "2": "collector", "3": "helper"}
    )  # badge id -> operator role
    thumbs_up_id: int = 10  # marker shown next to the badge while satisfied
    # where a thumbs-up card is held, in badge widths: [lateral towards the image centre, up]
    thumbs_offset: list[float] = msgspec.field(default_factory=lambda: [2.5, 2.5])
    thumbs_max_dx: float = 2.0  # max distance (badge widths) of a card from that expected spot
    dim_level: float = 20.0  # median grey below which detection is repeated on an equalised image
    # (light below ~0.1; above it the noisy equalised pass finds nothing more and costs 2-3x)
    # a human stays in view this many head frames after the badge was last seen (the arm passing
    # in front of the head camera hides a badge for a frame or two: PresenceMemory)
    keep_frames: int = 2


class LightConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    # Piecewise-linear map from measured brightness (median V of background pixels, 0..255)
    # to the light level [0, 1]; fitted by `python bench/calibrate_light.py`. Default: the
    # simulator's renderer (TinyRenderer, ambient 0.04..0.75, diffuse 0.02..0.45 over the
    # level, grey table (190, 190, 185)) and camera noise, measured by bench/calibrate_light.py:
    # linear, brightness = 21 + 211 * level.
    brightness: list[float] = msgspec.field(default_factory=lambda: [21.0, 232.0])
    level: list[float] = msgspec.field(default_factory=lambda: [0.0, 1.0])
    source: str = "background"  # background: low-saturation pixels; image: whole-image mean


class Config(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Perception service config."""

    primary: str = "right"  # primary arm / gripper
    urdf_path: str = ""  # Baxter URDF; "" = the example-robot-data copy in this environment
    ceiling: str = "ceiling"  # camera name of the table camera (RGB-D)
    head: str = "head"  # camera name of the human-facing camera
    width: int = 320  # expected image width (0: any)
    height: int = 240  # expected image height (0: any)
    wait_timeout: float = 0.5  # s wall, how long a tick waits for sensors stamped with it
    cv_threads: int = 1  # OpenCV worker threads (1: the pipeline runs on one core)
    stale_ticks: int = 2  # a source older than this many ticks is stale
    far: float = 10.0  # m, focus_distance when nothing is in focus
    held_radius: float = 0.08  # m, an object this close to a closed, holding tip is in the gripper
    towards_min_x: float = 0.55  # m, a primary tip this far forward (and this high) is held
    towards_min_z: float = 0.07  # m ...towards the humans: gripper_towards_human (showing a piece)
    keep_occluded: bool = True  # keep objects hidden by the arm (and the held one) in the scene
    occlusion_margin: float = 0.03  # m, something this much nearer than an object hides it
    region_keep: float = 0.8  # a partly hidden region showing less than this of its area keeps its extent
    # what covers a region is the arm: higher over the table than any piece on it (an assembled
    # piece is 8 cm); pieces standing in a removed basket's place kept it perceived forever
    region_cover_above: float = 0.10  # m
    # below this light estimate a frame cannot tell colours apart (docs/perception.md, "Darkness
    # costs sight": brick recall 0.84 at 0.20, 0.39 at 0.15): remembered objects that depth
    # still shows in place are kept instead of being dropped as unseen. 0 turns it off
    # the stored / basket counts are the largest of the last this many frames: a piece the arm
    # hides for a frame (missed, not kept) then seen again read as one more piece arriving,
    # which the goals and the task drive take for a piece put there (delta(count) > 0.5).
    # A real arrival shows at once; a piece taken out shows this many frames - 1 late.
    count_hold_frames: int = 3
    # pieces lying in these regions do not move by themselves: one that was seen there and is
    # not detected now is kept until its place is seen empty (depth shows the table or
    # something lower than its top over most of its top face), not only while something covers
    # its centre. Dropped while a finger or the arm hid part of it, a stored piece came back as
    # a new track and read as a piece stored (Fig. 9 session 6, case a). [] turns it off
    keep_placed_in: list[str] = msgspec.field(default_factory=lambda: ["storage_area", "basket"])
    # this fraction of a kept piece's top face showing lower than its top: its place is empty
    # (less: a piece remembered a little off, by a view of a part of it, was dropped though it
    # was still there)
    place_empty: float = 0.75
    # m (xy): two pieces stand at least a brick's side (4 cm) apart; a new detection of a piece
    # nearer than this to one already known (or to the held one) is a part of that one (the
    # hand hides the rest), not a new piece
    same_piece_xy: float = 0.035
    keep_in_dark_below: float = 0.25
    objects: ObjectsConfig = msgspec.field(default_factory=ObjectsConfig)
    tracking: TrackingConfig = msgspec.field(default_factory=TrackingConfig)
    attention: AttentionConfig = msgspec.field(default_factory=AttentionConfig)
    humans: HumansConfig = msgspec.field(default_factory=HumansConfig)
    light: LightConfig = msgspec.field(default_factory=LightConfig)
