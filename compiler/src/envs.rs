//! Built-in environment schemas: what each environment observes, how fast it samples,
//! what it accepts as actions. Written from the environments' source (robosuite 1.5.2,
//! panda-gym 3.0.7, Gymnasium 1.x) and checked against the real environments by the
//! Python test suite.
//!
//! A schema depends on the options (`control_freq` sets the sample period, `use_latch`
//! adds `handle_qpos`, `map` sets the lake size), so a family maps an id and its
//! options to a concrete [`EnvSchema`].

use crate::config::{KeySpec, ValueKind};
use crate::types::Ty;

/// Where the adapter reads a field from.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldSource {
    /// An observation key as the environment returns it.
    Key(String),
    /// `len` components of a flat key starting at `start`.
    Slice {
        key: String,
        start: usize,
        len: usize,
    },
    /// Computed by the adapter from the environment's state (FrozenLake's distances).
    Derived,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ObsField {
    pub name: String,
    pub ty: Ty,
    pub doc: String,
    pub source: FieldSource,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionSpace {
    /// Continuous actions in [-1, 1]^n.
    Box(usize),
    /// One of n actions.
    Discrete(usize),
}

impl std::fmt::Display for ActionSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ActionSpace::Box(n) => write!(f, "Box({n})"),
            ActionSpace::Discrete(n) => write!(f, "Discrete({n})"),
        }
    }
}

/// A concrete environment, options applied.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSchema {
    pub kind: &'static str,
    pub id: String,
    pub fields: Vec<ObsField>,
    pub action: ActionSpace,
    /// Seconds per sample; `None` for environments that step without physical time.
    pub sample_period: Option<f64>,
    /// Steps until the episode is truncated.
    pub episode_steps: u64,
    /// Exposes `achieved_goal` / `desired_goal` and `compute_reward` (HER can relabel).
    pub goal_env: bool,
    /// Whether the environment ends the episode itself on success.
    pub terminates_on_success: bool,
    /// The environment's own success criterion, in words.
    pub success: &'static str,
}

impl EnvSchema {
    pub fn field(&self, name: &str) -> Option<&ObsField> {
        self.fields.iter().find(|f| f.name == name)
    }
}

/// Option values after checking, as the family's `build` sees them.
pub type Options<'a> = &'a dyn Fn(&str) -> Option<crate::config::Const>;

pub struct EnvFamily {
    pub kind: &'static str,
    pub doc: &'static str,
    pub ids: &'static [&'static str],
    pub options: &'static [KeySpec],
    pub build: fn(&str, Options<'_>) -> EnvSchema,
}

pub fn families() -> &'static [EnvFamily] {
    &FAMILIES
}

pub fn family(kind: &str) -> Option<&'static EnvFamily> {
    FAMILIES.iter().find(|f| f.kind == kind)
}

static FAMILIES: [EnvFamily; 3] = [
    EnvFamily {
        kind: "robosuite",
        doc: "robosuite 1.5 manipulation with the Panda arm and an OSC_POSE controller",
        ids: &[
            "Door",
            "Lift",
            "PickPlace",
            "PickPlaceCan",
            "PickPlaceMilk",
            "PickPlaceBread",
            "PickPlaceCereal",
        ],
        options: &[
            KeySpec::new("robots", ValueKind::Str(&["Panda"]), "The robot; the built-in schema covers the Panda arm.", "\"Panda\""),
            KeySpec::new("controller", ValueKind::Str(&["OSC_POSE", "OSC_POSITION"]), "Arm controller: OSC_POSE (6-D delta pose) or OSC_POSITION (3-D delta position); the gripper adds one action.", "\"OSC_POSE\""),
            KeySpec::new("horizon", ValueKind::Int { min: 1, max: 1_000_000 }, "Episode length in steps.", "1000"),
            KeySpec::new("control_freq", ValueKind::Float { min: 1.0, min_incl: true, max: 500.0, max_incl: true }, "Control frequency in Hz (1 to 500); the sample period is 1/control_freq.", "20"),
            KeySpec::new("use_latch", ValueKind::Bool, "Door only: the handle must be turned before the door opens; adds `handle_qpos`.", "true"),
            KeySpec::new("reward_shaping", ValueKind::Bool, "Use robosuite's dense shaped reward (for RL experts) instead of the sparse one.", "false"),
        ],
        build: robosuite,
    },
    EnvFamily {
        kind: "panda_gym",
        doc: "panda-gym 3 goal-conditioned tasks (PyBullet)",
        ids: &["PandaReach-v3", "PandaPickAndPlace-v3"],
        options: &[
            KeySpec::new("reward_type", ValueKind::Str(&["sparse", "dense"]), "The environment's own reward: sparse (-1 until success) or dense (-distance).", "\"sparse\""),
            KeySpec::new("control_type", ValueKind::Str(&["ee", "joints"]), "Actions move the end effector (ee) or the 7 joints.", "\"ee\""),
            KeySpec::new("max_episode_steps", ValueKind::Int { min: 1, max: 1_000_000 }, "Steps before truncation.", "50"),
        ],
        build: panda_gym,
    },
    EnvFamily {
        kind: "gymnasium",
        doc: "Gymnasium toy-text grid worlds",
        ids: &["FrozenLake-v1", "FrozenLake8x8-v1"],
        options: &[
            KeySpec::new("map", ValueKind::Str(&["4x4", "8x8"]), "The built-in lake map.", "\"4x4\" (\"8x8\" for FrozenLake8x8-v1)"),
            KeySpec::new("is_slippery", ValueKind::Bool, "Stochastic moves; the paper uses the deterministic lake.", "false"),
            KeySpec::new("max_episode_steps", ValueKind::Int { min: 1, max: 1_000_000 }, "Steps before truncation.", "100 (200 for FrozenLake8x8-v1)"),
        ],
        build: frozen_lake,
    },
];

fn field(name: &str, ty: Ty, doc: &str) -> ObsField {
    ObsField {
        name: name.to_string(),
        ty,
        doc: doc.to_string(),
        source: FieldSource::Key(name.to_string()),
    }
}

fn slice(name: &str, key: &str, start: usize, len: usize, doc: &str) -> ObsField {
    ObsField {
        name: name.to_string(),
        ty: if len == 1 { Ty::Scalar } else { Ty::Vec(len) },
        doc: doc.to_string(),
        source: FieldSource::Slice {
            key: key.to_string(),
            start,
            len,
        },
    }
}

fn derived(name: &str, ty: Ty, doc: &str) -> ObsField {
    ObsField {
        name: name.to_string(),
        ty,
        doc: doc.to_string(),
        source: FieldSource::Derived,
    }
}

fn opt_f64(opts: Options<'_>, key: &str) -> Option<f64> {
    opts(key).and_then(|c| c.as_f64())
}

fn opt_bool(opts: Options<'_>, key: &str) -> Option<bool> {
    opts(key).and_then(|c| c.as_bool())
}

fn opt_str(opts: Options<'_>, key: &str) -> Option<String> {
    opts(key).and_then(|c| c.as_str().map(str::to_string))
}

fn robosuite(id: &str, opts: Options<'_>) -> EnvSchema {
    let control_freq = opt_f64(opts, "control_freq").unwrap_or(20.0);
    let horizon = opt_f64(opts, "horizon").unwrap_or(1000.0) as u64;
    let arm = match opt_str(opts, "controller").as_deref() {
        Some("OSC_POSITION") => 3,
        _ => 6,
    };
    let v = Ty::Vec;
    let mut fields = vec![
        field("robot0_joint_pos", v(7), "Arm joint angles (rad)."),
        field("robot0_joint_pos_cos", v(7), "cos of the joint angles."),
        field("robot0_joint_pos_sin", v(7), "sin of the joint angles."),
        field("robot0_joint_vel", v(7), "Arm joint velocities (rad/s)."),
        field("robot0_joint_acc", v(7), "Arm joint accelerations."),
        field(
            "robot0_eef_pos",
            v(3),
            "End-effector position, world frame (m).",
        ),
        field(
            "robot0_eef_quat",
            v(4),
            "End-effector body orientation (xyzw).",
        ),
        field(
            "robot0_eef_quat_site",
            v(4),
            "End-effector site orientation (xyzw).",
        ),
        field("robot0_gripper_qpos", v(2), "Finger joint positions."),
        field("robot0_gripper_qvel", v(2), "Finger joint velocities."),
    ];
    let mut object_len = 0;
    let mut push = |fields: &mut Vec<ObsField>, f: ObsField| {
        object_len += match f.ty {
            Ty::Vec(n) => n,
            _ => 1,
        };
        fields.push(f);
    };
    let success = match id {
        "Door" => {
            push(
                &mut fields,
                field("door_pos", v(3), "Door body position (m)."),
            );
            push(
                &mut fields,
                field("handle_pos", v(3), "Handle position (m)."),
            );
            push(
                &mut fields,
                field(
                    "hinge_qpos",
                    Ty::Scalar,
                    "Door hinge angle (rad); success when > 0.3.",
                ),
            );
            push(
                &mut fields,
                field(
                    "door_to_eef_pos",
                    v(3),
                    "Door position relative to the end effector (m).",
                ),
            );
            push(
                &mut fields,
                field(
                    "handle_to_eef_pos",
                    v(3),
                    "Handle position relative to the end effector (m).",
                ),
            );
            if opt_bool(opts, "use_latch").unwrap_or(true) {
                push(
                    &mut fields,
                    field(
                        "handle_qpos",
                        Ty::Scalar,
                        "Handle (latch) rotation (rad); only with use_latch.",
                    ),
                );
            }
            "hinge_qpos > 0.3 (robosuite Door._check_success)"
        }
        "Lift" => {
            push(&mut fields, field("cube_pos", v(3), "Cube position (m)."));
            push(
                &mut fields,
                field("cube_quat", v(4), "Cube orientation (xyzw)."),
            );
            push(
                &mut fields,
                field(
                    "gripper_to_cube_pos",
                    v(3),
                    "Cube position relative to the end effector (m).",
                ),
            );
            "cube lifted 0.04 m above the table (robosuite Lift._check_success)"
        }
        _ => {
            let objects: &[&str] = match id {
                "PickPlaceCan" => &["Can"],
                "PickPlaceMilk" => &["Milk"],
                "PickPlaceBread" => &["Bread"],
                "PickPlaceCereal" => &["Cereal"],
                _ => &["Milk", "Bread", "Cereal", "Can"],
            };
            for o in objects {
                push(
                    &mut fields,
                    field(
                        &format!("{o}_to_robot0_eef_pos"),
                        v(3),
                        "Object position in the end-effector frame (m).",
                    ),
                );
                push(
                    &mut fields,
                    field(
                        &format!("{o}_to_robot0_eef_quat"),
                        v(4),
                        "Object orientation in the end-effector frame.",
                    ),
                );
                push(
                    &mut fields,
                    field(
                        &format!("{o}_pos"),
                        v(3),
                        "Object position, world frame (m).",
                    ),
                );
                push(
                    &mut fields,
                    field(&format!("{o}_quat"), v(4), "Object orientation (xyzw)."),
                );
            }
            if objects.len() == 1 {
                "the object is in its bin (robosuite PickPlace._check_success)"
            } else {
                "all four objects are in their bins (robosuite PickPlace._check_success)"
            }
        }
    };
    fields.push(ObsField {
        name: "robot0_proprio_state".into(),
        ty: v(50),
        doc: "All robot0 proprioceptive keys concatenated (robosuite's `robot0_proprio-state`)."
            .into(),
        source: FieldSource::Key("robot0_proprio-state".into()),
    });
    fields.push(ObsField {
        name: "object_state".into(),
        ty: v(object_len),
        doc: "All object keys concatenated (robosuite's `object-state`).".into(),
        source: FieldSource::Key("object-state".into()),
    });
    EnvSchema {
        kind: "robosuite",
        id: id.to_string(),
        fields,
        action: ActionSpace::Box(arm + 1),
        // robosuite runs int(control_timestep / 0.002) MuJoCo substeps of 0.002 s per
        // step, so the sample period is 1/control_freq only when that divides evenly
        // (same float operations as robosuite, so the same rounding).
        sample_period: Some(((1.0 / control_freq) / 0.002).trunc().max(1.0) * 0.002),
        episode_steps: horizon,
        goal_env: false,
        terminates_on_success: false,
        success,
    }
}

fn panda_gym(id: &str, opts: Options<'_>) -> EnvSchema {
    let pick = id.starts_with("PandaPickAndPlace");
    let joints = opt_str(opts, "control_type").as_deref() == Some("joints");
    let obs_len = if pick { 19 } else { 6 };
    let mut fields = vec![
        ObsField {
            name: "observation".into(),
            ty: Ty::Vec(obs_len),
            doc: "The robot (and object) state vector.".into(),
            source: FieldSource::Key("observation".into()),
        },
        field(
            "achieved_goal",
            Ty::Vec(3),
            if pick {
                "Object position (m)."
            } else {
                "End-effector position (m)."
            },
        ),
        field("desired_goal", Ty::Vec(3), "Target position (m)."),
        slice("ee_pos", "observation", 0, 3, "End-effector position (m)."),
        slice(
            "ee_vel",
            "observation",
            3,
            3,
            "End-effector velocity (m/s).",
        ),
    ];
    if pick {
        fields.extend([
            slice(
                "fingers_width",
                "observation",
                6,
                1,
                "Distance between the fingers (m).",
            ),
            slice("object_pos", "observation", 7, 3, "Object position (m)."),
            slice(
                "object_rot",
                "observation",
                10,
                3,
                "Object orientation (Euler angles, rad).",
            ),
            slice(
                "object_vel",
                "observation",
                13,
                3,
                "Object linear velocity (m/s).",
            ),
            slice(
                "object_ang_vel",
                "observation",
                16,
                3,
                "Object angular velocity (rad/s).",
            ),
        ]);
    }
    let arm = if joints { 7 } else { 3 };
    EnvSchema {
        kind: "panda_gym",
        id: id.to_string(),
        fields,
        action: ActionSpace::Box(arm + usize::from(pick)),
        // PyBullet timestep 1/500 s × 20 substeps.
        sample_period: Some(0.04),
        episode_steps: opt_f64(opts, "max_episode_steps").unwrap_or(50.0) as u64,
        goal_env: true,
        terminates_on_success: true,
        success: "‖achieved_goal − desired_goal‖ < 0.05 (panda-gym is_success)",
    }
}

/// The built-in lake maps (Gymnasium's `MAPS`).
pub fn frozen_lake_map(size: &str) -> &'static [&'static str] {
    match size {
        "8x8" => &[
            "SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF",
            "FFFHFFFG",
        ],
        _ => &["SFFF", "FHFH", "FFFH", "HFFG"],
    }
}

fn frozen_lake(id: &str, opts: Options<'_>) -> EnvSchema {
    let default_map = if id == "FrozenLake8x8-v1" {
        "8x8"
    } else {
        "4x4"
    };
    let map = opt_str(opts, "map").unwrap_or_else(|| default_map.to_string());
    let steps = if map == "8x8" && id == "FrozenLake8x8-v1" {
        200.0
    } else {
        100.0
    };
    EnvSchema {
        kind: "gymnasium",
        id: id.to_string(),
        fields: vec![
            derived("row", Ty::Scalar, "Agent row (0 = top)."),
            derived("col", Ty::Scalar, "Agent column (0 = left)."),
            derived(
                "goal_dist",
                Ty::Scalar,
                "Manhattan distance from the agent to the goal tile.",
            ),
            derived(
                "hole_dist",
                Ty::Scalar,
                "Manhattan distance from the agent to the nearest hole (0 in a hole).",
            ),
            derived("hole", Ty::Bool, "The agent is on a hole tile."),
            derived("goal", Ty::Bool, "The agent is on the goal tile."),
        ],
        action: ActionSpace::Discrete(4),
        sample_period: None,
        episode_steps: opt_f64(opts, "max_episode_steps").unwrap_or(steps) as u64,
        goal_env: false,
        terminates_on_success: true,
        // The episode also ends (terminated) when the agent falls into a hole.
        success: "the agent reaches the goal tile G",
    }
}
