"""Generates characters/humanoid.xml and characters/quadruped.xml from the anatomy tables below
(sources in characters/README.md). Run: python characters/author_characters.py [OUT_DIR]."""
import math, json, os, sys
import numpy as np

OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))

def f(x):
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    if s in ("-0", ""):
        s = "0"
    return s

def v(*xs):
    return " ".join(f(x) for x in xs)

# =============================================================================================
# HUMANOID
# =============================================================================================
M = 75.0
H = 1.78
kL = H / 1.741   # de Leva male mean stature 1741 mm
# de Leva 1996 male: mass fraction, CoM fraction from proximal, r_gyr (sag=x, trans=y, long=z), length mm
DL = {
    "head":   (0.0694, 0.5002, (0.303, 0.315, 0.261), 242.9),   # from VERT
    "upper":  (0.1596, 0.5066, (0.505, 0.320, 0.465), 242.1),   # CERV-XYPH
    "middle": (0.1633, 0.4502, (0.482, 0.383, 0.468), 215.5),   # XYPH-OMPH
    "lower":  (0.1117, 0.6115, (0.615, 0.551, 0.587), 145.7),   # OMPH-MIDH
    "uarm":   (0.0271, 0.5772, (0.285, 0.269, 0.158), 281.7),
    "farm":   (0.0162, 0.4574, (0.276, 0.265, 0.121), 268.9),
    "hand":   (0.0061, 0.7900, (0.628, 0.513, 0.401), 86.2),
    "thigh":  (0.1416, 0.4095, (0.329, 0.329, 0.149), 422.2),
    "shank":  (0.0433, 0.4395, (0.251, 0.246, 0.102), 440.3),
    "foot":   (0.0137, 0.4415, (0.257, 0.245, 0.124), 258.1),
}
L = {k: val[3] / 1000.0 * kL for k, val in DL.items()}
m = {k: val[0] * M for k, val in DL.items()}

def inertia(k):
    r = DL[k][2]
    return np.array([m[k] * (r[0] * L[k]) ** 2, m[k] * (r[1] * L[k]) ** 2, m[k] * (r[2] * L[k]) ** 2])

ankle_h = 0.039 * H                          # Drillis & Contini ankle height
hip_h = ankle_h + L["shank"] + L["thigh"]    # root (pelvis origin = mid hip joint centre) height
trunk_head = L["lower"] + L["middle"] + L["upper"] + L["head"]
c = (H - hip_h) / trunk_head                 # vertical compression of trunk/head (they are inclined)
Vlow, Vmid, Vup, Vhead = (L[k] * c for k in ("lower", "middle", "upper", "head"))
shoulder_h = 0.818 * H - 0.035               # acromion height (Drillis-Contini) minus 35 mm to the GH centre
hip_y = 0.084887 * H / 1.62                  # DeepMimic/AMP hip half-width scaled by stature
sh_y = 0.20                                  # DeepMimic 0.18311 * 1.78/1.62 = 0.201
torso_z = Vlow
neck_z = Vmid + Vup
shoulder_z = shoulder_h - hip_h - torso_z

# link inertials (pos, mass, diag)
hum = {}
hum["pelvis"] = ((0, 0, Vlow * (1 - DL["lower"][1])), m["lower"], inertia("lower"))
# torso = middle + upper trunk combined
zc_mid = Vmid - DL["middle"][1] * Vmid
zc_up = neck_z - DL["upper"][1] * Vup
mt = m["middle"] + m["upper"]
zt = (m["middle"] * zc_mid + m["upper"] * zc_up) / mt
It = inertia("middle") + inertia("upper")
for mm, zz in ((m["middle"], zc_mid), (m["upper"], zc_up)):
    d = zz - zt
    It = It + mm * np.array([d * d, d * d, 0.0])
hum["torso"] = ((0, 0, zt), mt, It)
hum["head"] = ((0, 0, Vhead * (1 - DL["head"][1])), m["head"], inertia("head"))
hum["upper_arm"] = ((0, 0, -DL["uarm"][1] * L["uarm"]), m["uarm"], inertia("uarm"))
hum["lower_arm"] = ((0, 0, -DL["farm"][1] * L["farm"]), m["farm"], inertia("farm"))
hum["hand"] = ((0, 0, -DL["hand"][1] * L["hand"]), m["hand"], inertia("hand"))
hum["thigh"] = ((0, 0, -DL["thigh"][1] * L["thigh"]), m["thigh"], inertia("thigh"))
hum["shin"] = ((0, 0, -DL["shank"][1] * L["shank"]), m["shank"], inertia("shank"))
heel = 0.055
foot_com_x = -heel + DL["foot"][1] * L["foot"]
rf = DL["foot"][2]
If = np.array([m["foot"] * (rf[2] * L["foot"]) ** 2,   # x = long axis of the foot
               m["foot"] * (rf[1] * L["foot"]) ** 2,   # y = transverse (flexion) axis
               m["foot"] * (rf[0] * L["foot"]) ** 2])  # z = remaining (sagittal-table) axis
hum["foot"] = ((foot_com_x, 0, -0.035), m["foot"], If)

# gains: kp_max = 2 x DeepMimic kp (capped at 1000), kd = kp/10; torque = DeepMimic TorqueLim x (75/45)(1.78/1.62)
tscale = (75.0 / 45.0) * (1.78 / 1.62)
def r5(x):
    return 5 * round(x / 5)
DM = {  # DeepMimic kp, TorqueLim
    "abdomen": (1000, 200), "neck": (100, 50), "hip": (500, 200), "knee": (500, 150), "ankle": (400, 90),
    "shoulder": (400, 100), "elbow": (300, 60),
}
HG = {}
for k, (kp, tl) in DM.items():
    HG[k] = (min(2 * kp, 1000), r5(tl * tscale))
HG["wrist"] = (200, 30)

# joint ranges: list of (axis, lo, hi) in FILE ORDER; per side where asymmetric
def hum_ranges(joint, side):
    s = 1 if side == "left" else -1  # mirror sign for x and z
    def mir(lo, hi):  # ranges given for the LEFT side; right side mirrors x/z
        return (lo, hi) if s == 1 else (-hi, -lo)
    if joint == "abdomen":
        return [("y", -25, 80), ("x", -35, 35), ("z", -45, 45)]
    if joint == "neck":
        return [("z", -60, 60), ("y", -45, 45), ("x", -45, 45)]
    if joint == "shoulder":
        return [("y", -180, 60), ("z", -70, 70), ("x", *mir(-45, 180))]
    if joint == "elbow":
        return [("y", -150, 0), ("x", -5, 5), ("z", -10, 10)]
    if joint == "wrist":
        return [("z", -80, 80), ("y", -20, 30), ("x", *mir(-80, 70))]
    if joint == "hip":
        return [("y", -120, 30), ("x", *mir(-30, 45)), ("z", -45, 45)]
    if joint == "knee":
        return [("y", 0, 150), ("x", -5, 5), ("z", -10, 10)]
    if joint == "ankle":
        return [("y", -20, 50), ("x", *mir(-35, 15)), ("z", *mir(-20, 10))]
    raise KeyError(joint)

ARM = {"abdomen": "trunk", "neck": "neck", "shoulder": "prox", "hip": "prox", "elbow": "mid", "knee": "mid",
       "wrist": "distal", "ankle": "distal"}

AXIS = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}

class XML:
    def __init__(self):
        self.lines = []
        self.ind = 0
    def add(self, s):
        self.lines.append("  " * self.ind + s)
    def open(self, s):
        self.add(s)
        self.ind += 1
    def close(self, s):
        self.ind -= 1
        self.add(s)
    def text(self):
        return "\n".join(self.lines) + "\n"

def joint_block(x, jname, ranges, klass, actuators, gains):
    for ax, lo, hi in ranges:
        x.add(f'<joint name="{jname}_{ax}" type="hinge" class="{klass}" axis="{AXIS[ax]}" range="{f(lo)} {f(hi)}"/>')
        kp, tl = gains
        actuators.append(f'<position name="{jname}_{ax}" joint="{jname}_{ax}" kp="{f(kp)}" kv="{f(kp / 10)}" '
                         f'forcelimited="true" forcerange="-{f(tl)} {f(tl)}"/>')

def inertial(x, data):
    pos, mass, I = data
    x.add(f'<inertial pos="{v(*pos)}" mass="{f(mass)}" diaginertia="{v(*I)}"/>')

def begin(x, model, comment, rgba):
    """<mujoco> with its comment, compiler, option and the root <default>'s own lines; the <default> stays open."""
    x.open(f'<mujoco model="{model}">')
    for line in comment:
        x.add(line)
    x.add('<compiler angle="degree"/>')
    x.add('<option timestep="0.0041666667" gravity="0 0 -9.81"/>')
    x.open('<default>')
    x.add('<joint type="hinge" armature="0.01" damping="0"/>')
    x.add(f'<geom contype="1" conaffinity="1" condim="3" friction="1 0.005 0.0001" rgba="{rgba}"/>')
    x.add('<position forcelimited="true"/>')

def default_class(x, name, line):
    x.open(f'<default class="{name}">')
    x.add(line)
    x.close('</default>')

def open_world(x):
    """Closes the <default> and opens <worldbody> with its light and floor."""
    x.close('</default>')
    x.open('<worldbody>')
    x.add('<light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>')
    x.add('<geom name="floor" type="plane" size="0 0 0.1" rgba="0.6 0.6 0.6 1"/>')

def end(x, acts, custom):
    """Closes <worldbody>, then the <actuator> and <custom> sections and <mujoco>; the file's text."""
    x.close('</worldbody>')
    x.open('<actuator>')
    for a in acts:
        x.add(a)
    x.close('</actuator>')
    x.open('<custom>')
    for line in custom:
        x.add(line)
    x.close('</custom>')
    x.close('</mujoco>')
    return x.text()

def humanoid_head(x, acts):
    x.open(f'<body name="head" pos="0 0 {f(neck_z)}">')
    joint_block(x, "neck", hum_ranges("neck", None), "neck", acts, HG["neck"])
    inertial(x, hum["head"])
    x.add('<geom name="neck" type="capsule" class="skin" fromto="0 0 0 0 0 0.06" size="0.05"/>')
    x.add(f'<geom name="head" type="sphere" class="skin" pos="0 0 {f(Vhead - 0.10)}" size="0.10"/>')
    x.close('</body>')

def humanoid_arm(x, acts, side, sy):
    x.open(f'<body name="{side}_upper_arm" pos="0 {f(sy * sh_y)} {f(shoulder_z)}">')
    joint_block(x, f"{side}_shoulder", hum_ranges("shoulder", side), "prox", acts, HG["shoulder"])
    inertial(x, hum["upper_arm"])
    x.add(f'<geom name="{side}_upper_arm" type="capsule" class="cloth" fromto="0 0 -0.04 0 0 {f(-L["uarm"] + 0.045)}" size="0.045"/>')
    x.open(f'<body name="{side}_lower_arm" pos="0 0 {f(-L["uarm"])}">')
    joint_block(x, f"{side}_elbow", hum_ranges("elbow", side), "mid", acts, HG["elbow"])
    inertial(x, hum["lower_arm"])
    x.add(f'<geom name="{side}_lower_arm" type="capsule" class="skin" fromto="0 0 -0.035 0 0 {f(-L["farm"] + 0.04)}" size="0.035"/>')
    x.open(f'<body name="{side}_hand" pos="0 0 {f(-L["farm"])}">')
    joint_block(x, f"{side}_wrist", hum_ranges("wrist", side), "distal", acts, HG["wrist"])
    inertial(x, hum["hand"])
    x.add(f'<geom name="{side}_hand" type="capsule" class="skin" fromto="0 0 -0.035 0 0 -0.155" size="0.032"/>')
    x.close('</body>')
    x.close('</body>')
    x.close('</body>')

def humanoid_leg(x, acts, side, sy):
    foot_half = (L["foot"] / 2, 0.049, (ankle_h - 0.015) / 2)
    foot_pos = (-heel + L["foot"] / 2, 0, -ankle_h + foot_half[2])
    x.open(f'<body name="{side}_thigh" pos="0 {f(sy * hip_y)} 0">')
    joint_block(x, f"{side}_hip", hum_ranges("hip", side), "prox", acts, HG["hip"])
    inertial(x, hum["thigh"])
    x.add(f'<geom name="{side}_thigh" type="capsule" class="cloth" fromto="0 0 -0.09 0 0 {f(-L["thigh"] + 0.065)}" size="0.065"/>')
    x.open(f'<body name="{side}_shin" pos="0 0 {f(-L["thigh"])}">')
    joint_block(x, f"{side}_knee", hum_ranges("knee", side), "mid", acts, HG["knee"])
    inertial(x, hum["shin"])
    x.add(f'<geom name="{side}_shin" type="capsule" class="cloth" fromto="0 0 -0.06 0 0 {f(-L["shank"] + 0.06)}" size="0.055"/>')
    x.open(f'<body name="{side}_foot" pos="0 0 {f(-L["shank"])}">')
    joint_block(x, f"{side}_ankle", hum_ranges("ankle", side), "distal", acts, HG["ankle"])
    inertial(x, hum["foot"])
    x.add(f'<geom name="{side}_foot" type="box" class="shoe" pos="{v(*foot_pos)}" size="{v(*foot_half)}"/>')
    x.close('</body>')
    x.close('</body>')
    x.close('</body>')

HUMANOID_COMMENT = (
    '<!-- warp-regail humanoid: 75 kg, 1.78 m adult male, de Leva (1996) segment parameters.',
    '     z up, faces +x, +y is its left; q = 0: standing, arms hanging, soles on z = 0.',
    '     Every 3-DOF joint = three hinges composed as intrinsic Euler angles in file order.',
    '     Generated numbers; see characters/README.md for sources and derivations. -->',
)

def humanoid():
    x = XML()
    acts = []
    begin(x, "humanoid", HUMANOID_COMMENT, "0.80 0.62 0.50 1")
    for name, arm in (("trunk", 0.01), ("neck", 0.02), ("prox", 0.01), ("mid", 0.015), ("distal", 0.03)):
        default_class(x, name, f'<joint armature="{f(arm)}"/>')
    for name, rgba in (("skin", "0.80 0.62 0.50 1"), ("cloth", "0.25 0.35 0.60 1"), ("shoe", "0.20 0.20 0.20 1")):
        default_class(x, name, f'<geom rgba="{rgba}"/>')
    open_world(x)
    # pelvis
    x.open(f'<body name="pelvis" pos="0 0 {f(hip_h)}">')
    x.add('<freejoint name="root"/>')
    inertial(x, hum["pelvis"])
    x.add(f'<geom name="pelvis" type="capsule" class="cloth" fromto="0 -0.05 0.05 0 0.05 0.05" size="0.095"/>')
    # torso
    x.open(f'<body name="torso" pos="0 0 {f(torso_z)}">')
    joint_block(x, "abdomen", hum_ranges("abdomen", None), "trunk", acts, HG["abdomen"])
    inertial(x, hum["torso"])
    x.add('<geom name="abdomen" type="capsule" class="cloth" fromto="0 -0.04 0.10 0 0.04 0.10" size="0.10"/>')
    x.add(f'<geom name="chest" type="capsule" class="cloth" fromto="0 -0.05 {f(shoulder_z - 0.03)} 0 0.05 {f(shoulder_z - 0.03)}" size="0.11"/>')
    humanoid_head(x, acts)
    # arms (right first, AMP order)
    for side, sy in (("right", -1), ("left", 1)):
        humanoid_arm(x, acts, side, sy)
    x.close('</body>')  # torso
    # legs
    for side, sy in (("right", -1), ("left", 1)):
        humanoid_leg(x, acts, side, sy)
    x.close('</body>')  # pelvis
    return end(x, acts, [
        '<text name="regail_feet" data="right_foot left_foot"/>',
        '<text name="regail_hands" data="right_hand left_hand"/>',
        '<text name="regail_head" data="head"/>',
        '<text name="regail_neck" data="torso"/>',
        f'<numeric name="regail_head_top" data="0 0 {f(Vhead)}"/>',
        '<numeric name="regail_gaze_axis" data="1 0 0"/>',
    ])

# =============================================================================================
# QUADRUPED (dog)
# =============================================================================================
S = 1.10   # scale on AI4Animation/MANN dog bone lengths
BONE = {k: b * S for k, b in dict(spine=0.190, thorax=0.225, neck=0.140, head=0.170, humerus=0.152, radius=0.178,
                                   manus=0.072, femur=0.160, tibia=0.180, pes=0.108, hipoff=0.108).items()}
DOG_M = 30.0
# mass fractions (see README)
DF = {"pelvis": 0.2416, "chest": 0.34, "neck": 0.04, "head": 0.06,
      "f_upper": 0.030, "f_lower": 0.016, "f_paw": 0.0072,
      "h_upper": 0.070, "h_lower": 0.026, "h_paw": 0.010}

def deg(a):
    return math.radians(a)

hum_ang = 30.0   # humerus: 30 deg from vertical, distal end caudal
fem_ang = 20.0   # femur: 20 deg from vertical, distal end cranial
tib_ang = 30.0   # tibia: 30 deg from vertical, distal end caudal
elbow_rel = np.array([-BONE["humerus"] * math.sin(deg(hum_ang)), 0, -BONE["humerus"] * math.cos(deg(hum_ang))])
carpus_rel = np.array([0, 0, -BONE["radius"]])
stifle_rel = np.array([BONE["femur"] * math.sin(deg(fem_ang)), 0, -BONE["femur"] * math.cos(deg(fem_ang))])
tarsus_rel = np.array([-BONE["tibia"] * math.sin(deg(tib_ang)), 0, -BONE["tibia"] * math.cos(deg(tib_ang))])
carpus_h = 0.070
tarsus_h = 0.105
fpaw_r, hpaw_r = 0.028, 0.026
fpaw_c = np.array([0.028, 0, -carpus_h + fpaw_r])
hpaw_c = np.array([0.025, 0, -tarsus_h + hpaw_r])
gh_h = carpus_h - carpus_rel[2] - elbow_rel[2]
hip_h_d = tarsus_h - tarsus_rel[2] - stifle_rel[2]
hip_rel = np.array([-0.064, 0.06, -0.081])          # Hips -> hip joint (dog3d offset / 1.3 * 1.1), |.| = 0.119
pelvis_z = hip_h_d - hip_rel[2]
spine_pos = np.array([BONE["spine"], 0, 0])
gh_rel = np.array([0.257, 0.08, gh_h - pelvis_z])   # chest frame
neck_pos = np.array([BONE["thorax"], 0, 0.02])
nk = BONE["neck"] / math.sqrt(2)
head_pos = np.array([nk, 0, nk])
chest_r, chest_zc = 0.12, -0.095

def rot_y(a):
    ca, sa = math.cos(a), math.sin(a)
    return np.array([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])

def cyl_inertia(mass, r, length, direction):
    """Solid cylinder along `direction`; inertia tensor in link frame, return its diagonal."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    I_ax = 0.5 * mass * r * r
    I_tr = mass * (3 * r * r + length * length) / 12
    Imat = I_tr * np.eye(3) + (I_ax - I_tr) * np.outer(d, d)
    return np.diag(Imat).copy()

def ell_inertia(mass, a, b, c):
    return np.array([mass * (b * b + c * c) / 5, mass * (a * a + c * c) / 5, mass * (a * a + b * b) / 5])

dm = {k: frac * DOG_M for k, frac in DF.items()}
dog = {}
dog["pelvis"] = ((0.03, 0, -0.075), dm["pelvis"], ell_inertia(dm["pelvis"], 0.17, 0.09, 0.095))
dog["chest"] = ((0.12, 0, -0.10), dm["chest"], ell_inertia(dm["chest"], 0.20, 0.11, 0.13))
dog["neck"] = ((0.045, 0, 0.045), dm["neck"], cyl_inertia(dm["neck"], 0.05, BONE["neck"], (1, 0, 1)))
dog["head"] = ((0.06, 0, -0.01), dm["head"], ell_inertia(dm["head"], 0.11, 0.06, 0.06))
dog["f_upper"] = (tuple(0.42 * elbow_rel), dm["f_upper"], cyl_inertia(dm["f_upper"], 0.035, BONE["humerus"], elbow_rel))
dog["f_lower"] = (tuple(0.40 * carpus_rel), dm["f_lower"], cyl_inertia(dm["f_lower"], 0.022, BONE["radius"], carpus_rel))
dog["f_paw"] = ((0.015, 0, -0.040), dm["f_paw"], ell_inertia(dm["f_paw"], 0.03, 0.025, 0.035))
dog["h_upper"] = (tuple(0.40 * stifle_rel), dm["h_upper"], cyl_inertia(dm["h_upper"], 0.05, BONE["femur"], stifle_rel))
dog["h_lower"] = (tuple(0.38 * tarsus_rel), dm["h_lower"], cyl_inertia(dm["h_lower"], 0.025, BONE["tibia"], tarsus_rel))
dog["h_paw"] = ((0.012, 0, -0.050), dm["h_paw"], ell_inertia(dm["h_paw"], 0.03, 0.025, 0.05))

# DeepMimic dog3d kp and TorqueLim; kp_max = 2 x kp, kd = kp/10, torque x (30/29.25)(1.1/1.25)
DOG3D = {"spine": (500, 200), "neck": (100, 80), "head": (50, 50), "shoulder": (200, 150), "elbow": (200, 100),
         "carpus": (100, 80), "hip": (300, 200), "stifle": (200, 150), "tarsus": (150, 100)}
dscale = (30.0 / 29.25) * (1.10 / 1.25)
DG = {k: (2 * kp, r5(tl * dscale)) for k, (kp, tl) in DOG3D.items()}

def dog_ranges(joint, side):
    s = 1 if side == "left" else -1
    def mir(lo, hi):
        return (lo, hi) if s == 1 else (-hi, -lo)
    if joint == "spine":
        return [("y", -25, 25), ("z", -25, 25), ("x", -20, 20)]
    if joint == "neck":
        return [("z", -60, 60), ("y", -30, 50), ("x", -45, 45)]
    if joint == "head":
        return [("y", -45, 45), ("z", -40, 40), ("x", -30, 30)]
    if joint == "shoulder":
        return [("y", -45, 63), ("x", *mir(-15, 30)), ("z", -20, 20)]
    if joint == "elbow":
        return [("y", -114, 15), ("x", -5, 5), ("z", -15, 15)]
    if joint == "carpus":
        return [("y", -10, 154), ("x", *mir(-7, 12)), ("z", -10, 10)]
    if joint == "hip":
        return [("y", -50, 62), ("x", *mir(-10, 50)), ("z", -20, 20)]
    if joint == "stifle":
        return [("y", -32, 88), ("x", -5, 5), ("z", -10, 10)]
    if joint == "tarsus":
        return [("y", -101, 24), ("x", -10, 10), ("z", -10, 10)]
    raise KeyError(joint)

DARM = {"spine": "trunk", "neck": "prox", "head": "mid", "shoulder": "prox", "hip": "prox", "elbow": "mid",
        "stifle": "mid", "carpus": "distal", "tarsus": "distal"}

def capsule_along(p0, p1, t0, t1):
    a = np.asarray(p0) + t0 * (np.asarray(p1) - np.asarray(p0))
    b = np.asarray(p0) + t1 * (np.asarray(p1) - np.asarray(p0))
    return v(*a, *b)

def quadruped_head(x, acts):
    """Neck and head, children of the chest."""
    x.open(f'<body name="neck" pos="{v(*neck_pos)}">')
    joint_block(x, "neck", dog_ranges("neck", None), DARM["neck"], acts, DG["neck"])
    inertial(x, dog["neck"])
    x.add('<geom name="neck" type="capsule" class="coat" fromto="0 0 0 0.09 0 0.09" size="0.05"/>')
    x.open(f'<body name="head" pos="{v(*head_pos)}">')
    joint_block(x, "head", dog_ranges("head", None), DARM["head"], acts, DG["head"])
    inertial(x, dog["head"])
    x.add('<geom name="cranium" type="sphere" class="coat" pos="0.03 0 0" size="0.065"/>')
    x.add(f'<geom name="muzzle" type="capsule" class="coat" fromto="0.06 0 -0.02 {f(BONE["head"] - 0.032)} 0 -0.04" size="0.032"/>')
    x.close('</body>')
    x.close('</body>')

def front_leg(x, acts, side, sy):
    p = f"front_{side}"
    x.open(f'<body name="{p}_upper" pos="{v(gh_rel[0], sy * gh_rel[1], gh_rel[2])}">')
    joint_block(x, f"{p}_shoulder", dog_ranges("shoulder", side), DARM["shoulder"], acts, DG["shoulder"])
    inertial(x, dog["f_upper"])
    x.add(f'<geom name="{p}_upper" type="capsule" class="coat" fromto="{capsule_along((0, 0, 0), elbow_rel, 0.08, 0.85)}" size="0.035"/>')
    x.open(f'<body name="{p}_lower" pos="{v(*elbow_rel)}">')
    joint_block(x, f"{p}_elbow", dog_ranges("elbow", side), DARM["elbow"], acts, DG["elbow"])
    inertial(x, dog["f_lower"])
    x.add(f'<geom name="{p}_lower" type="capsule" class="coat" fromto="0 0 -0.02 0 0 {f(carpus_rel[2] + 0.025)}" size="0.022"/>')
    x.open(f'<body name="{p}_paw" pos="{v(*carpus_rel)}">')
    joint_block(x, f"{p}_carpus", dog_ranges("carpus", side), DARM["carpus"], acts, DG["carpus"])
    inertial(x, dog["f_paw"])
    x.add(f'<geom name="{p}_pastern" type="capsule" class="coat" fromto="0 0 -0.005 0.012 0 -0.03" size="0.018"/>')
    x.add(f'<geom name="{p}_paw" type="sphere" class="pad" pos="{v(*fpaw_c)}" size="{f(fpaw_r)}"/>')
    x.close('</body>')
    x.close('</body>')
    x.close('</body>')

def hind_leg(x, acts, side, sy):
    p = f"hind_{side}"
    x.open(f'<body name="{p}_upper" pos="{v(hip_rel[0], sy * hip_rel[1], hip_rel[2])}">')
    joint_block(x, f"{p}_hip", dog_ranges("hip", side), DARM["hip"], acts, DG["hip"])
    inertial(x, dog["h_upper"])
    x.add(f'<geom name="{p}_upper" type="capsule" class="coat" fromto="{capsule_along((0, 0, 0), stifle_rel, 0.12, 0.82)}" size="0.042"/>')
    x.open(f'<body name="{p}_lower" pos="{v(*stifle_rel)}">')
    joint_block(x, f"{p}_stifle", dog_ranges("stifle", side), DARM["stifle"], acts, DG["stifle"])
    inertial(x, dog["h_lower"])
    x.add(f'<geom name="{p}_lower" type="capsule" class="coat" fromto="{capsule_along((0, 0, 0), tarsus_rel, 0.10, 0.88)}" size="0.024"/>')
    x.open(f'<body name="{p}_paw" pos="{v(*tarsus_rel)}">')
    joint_block(x, f"{p}_tarsus", dog_ranges("tarsus", side), DARM["tarsus"], acts, DG["tarsus"])
    inertial(x, dog["h_paw"])
    x.add(f'<geom name="{p}_pastern" type="capsule" class="coat" fromto="0 0 -0.005 0.012 0 -0.055" size="0.018"/>')
    x.add(f'<geom name="{p}_paw" type="sphere" class="pad" pos="{v(*hpaw_c)}" size="{f(hpaw_r)}"/>')
    x.close('</body>')
    x.close('</body>')
    x.close('</body>')

QUADRUPED_COMMENT = (
    '<!-- warp-regail quadruped: a 30 kg dog, 0.55 m at the withers, AI4Animation/MANN dog bone lengths x 1.1.',
    '     z up, faces +x, +y is its left; q = 0: standing, paws on z = 0.',
    '     Every 3-DOF joint = three hinges composed as intrinsic Euler angles in file order.',
    '     Generated numbers; see characters/README.md for sources and derivations. -->',
)

def quadruped():
    x = XML()
    acts = []
    begin(x, "quadruped", QUADRUPED_COMMENT, "0.55 0.40 0.25 1")
    for name, arm in (("trunk", 0.01), ("prox", 0.015), ("mid", 0.02), ("distal", 0.03)):
        default_class(x, name, f'<joint armature="{f(arm)}"/>')
    for name, rgba in (("coat", "0.55 0.40 0.25 1"), ("dark", "0.22 0.16 0.10 1"), ("pad", "0.12 0.10 0.08 1")):
        default_class(x, name, f'<geom rgba="{rgba}"/>')
    open_world(x)
    x.open(f'<body name="pelvis" pos="0 0 {f(pelvis_z)}">')
    x.add('<freejoint name="root"/>')
    inertial(x, dog["pelvis"])
    x.add('<geom name="pelvis" type="capsule" class="dark" fromto="-0.07 0 -0.07 0.14 0 -0.075" size="0.09"/>')
    x.open(f'<body name="chest" pos="{v(*spine_pos)}">')
    joint_block(x, "spine", dog_ranges("spine", None), DARM["spine"], acts, DG["spine"])
    inertial(x, dog["chest"])
    x.add(f'<geom name="chest" type="capsule" class="dark" fromto="0 0 {f(chest_zc)} 0.19 0 {f(chest_zc)}" size="{f(chest_r)}"/>')
    quadruped_head(x, acts)
    for side, sy in (("right", -1), ("left", 1)):
        front_leg(x, acts, side, sy)
    x.close('</body>')  # chest
    for side, sy in (("right", -1), ("left", 1)):
        hind_leg(x, acts, side, sy)
    x.close('</body>')  # pelvis
    return end(x, acts, [
        '<text name="regail_feet" data="front_right_paw front_left_paw hind_right_paw hind_left_paw"/>',
        '<text name="regail_head" data="head"/>',
        '<text name="regail_neck" data="neck"/>',
        '<numeric name="regail_head_top" data="0.03 0 0.065"/>',
        '<numeric name="regail_gaze_axis" data="1 0 0"/>',
    ])

if __name__ == "__main__":
    with open(f"{OUT}/humanoid.xml", "w") as fh:
        fh.write(humanoid())
    with open(f"{OUT}/quadruped.xml", "w") as fh:
        fh.write(quadruped())
    info = dict(hip_h=hip_h, c=c, Vlow=Vlow, Vmid=Vmid, Vup=Vup, Vhead=Vhead, shoulder_h=shoulder_h,
                shoulder_z=shoulder_z, hip_y=hip_y, L=L, m=m, HG=HG, tscale=tscale, DG=DG, dscale=dscale,
                gh_h=gh_h, hip_h_d=hip_h_d, pelvis_z=pelvis_z, withers=pelvis_z + chest_zc + chest_r, dm=dm)
    print(json.dumps(info, indent=1, default=float))
