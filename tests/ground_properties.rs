//! Property test of the pure ground-station core: random sequences of messages with random
//! field values (every message of the dialect with a random payload, and the commands, set
//! points, parameters and sticks a client can send, with special floats) interleaved with
//! lockstep steps never panic, and never leave the vehicle flying toward a non-finite or
//! out-of-bounds target, or the controllers with a non-finite output or motor command.

// Clients still send SET_MODE, superseded in 2015: it must be fuzzed too.
#![allow(deprecated)]

use autopilot::control::{Measurement, V3};
use autopilot::flight::bounds::{self, VelocityLimits};
use autopilot::flight::{Phase, Setpoint};
use autopilot::link::ground::{GroundStation, Incoming, LinkId, Route};
use autopilot::link::personality::Personality;
use autopilot::params::{Param, ParamStore, DEFINITIONS};
use autopilot::pilot::Pilot;
use hil::geo::Home;
use hil::Actuation;
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavModeFlag, PositionTargetTypemask, COMMAND_INT_DATA, COMMAND_LONG_DATA,
    PARAM_SET_DATA, SET_MODE_DATA, SET_POSITION_TARGET_GLOBAL_INT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, Message};
use num_traits::FromPrimitive;
use proptest::prelude::*;
use std::net::SocketAddr;

/// Floats a client may send: anything, and the values that break naive code.
fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<f32>(),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(1e38),
        Just(-1e38),
        Just(0.0),
        Just(1.0),
        Just(21196.0),
        -1e4f32..1e4f32,
    ]
}

/// The commands the core implements, and a few it does not.
const COMMANDS: &[u32] = &[400, 22, 21, 20, 17, 176, 192, 178, 511, 512, 520, 519, 245, 300, 224, 193, 16, 31, 1];

/// One message from a client.
fn message() -> impl Strategy<Value = MavMessage> {
    let command = (prop::sample::select(COMMANDS), prop::array::uniform7(float())).prop_map(|(id, p)| {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: MavCmd::from_u32(id).unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT),
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        })
    });
    let command_int =
        (prop::sample::select(COMMANDS), prop::array::uniform4(float()), any::<i32>(), any::<i32>(), float(), 0u8..12)
            .prop_map(|(id, p, x, y, z, frame)| {
                MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                    param1: p[0],
                    param2: p[1],
                    param3: p[2],
                    param4: p[3],
                    x,
                    y,
                    z,
                    command: MavCmd::from_u32(id).unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT),
                    target_system: 1,
                    target_component: 1,
                    frame: MavFrame::from_u8(frame).unwrap_or(MavFrame::MAV_FRAME_GLOBAL),
                    current: 0,
                    autocontinue: 0,
                })
            });
    let param = (0..DEFINITIONS.len(), float(), 1u8..10).prop_map(|(i, v, t)| {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: DEFINITIONS[i].name.into(),
            param_type: mavlink::dialects::common::MavParamType::from_u8(t).unwrap_or_default(),
        })
    });
    // Every message of the dialect with random bytes as its payload (random floats, enums,
    // masks and targets), biased toward the ones the core handles.
    let handled = [11u32, 23, 44, 47, 51, 69, 70, 73, 76, 75, 81, 82, 84, 86, 0, 4, 110, 111, 117, 119, 256];
    let id = prop_oneof![prop::sample::select(handled.to_vec()), 0u32..400, 10_000u32..13_000];
    let random = (id, prop::collection::vec(any::<u8>(), 0..=255), any::<bool>()).prop_filter_map(
        "a payload the dialect parses",
        |(id, mut payload, ours)| {
            if ours && payload.len() > 2 {
                // Address most of them to this vehicle.
                payload[0] = 1;
                payload[1] = 1;
            }
            MavMessage::parse(MavlinkVersion::V2, id, &payload).ok()
        },
    );
    // PX4 modes: offboard, position, loiter, mission, RTL, land, take-off.
    let modes = [393_216u32, 196_608, 50_593_792, 67_371_008, 84_148_224, 100_925_440, 33_816_576];
    let mode = prop::sample::select(modes.to_vec()).prop_map(|custom_mode| {
        MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode,
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        })
    });
    prop_oneof![3 => command, 2 => command_int, 2 => param, 2 => mode, 6 => setpoint(), 4 => random]
}

/// Offboard set points with random fields.
fn setpoint() -> impl Strategy<Value = MavMessage> {
    // Position, velocity, position + velocity, yaw rate, and any mask.
    let mask = prop_oneof![Just(0x9F8u16), Just(0xDC7), Just(0xDC0), Just(0x5F8), Just(0x5C7), any::<u16>()];
    let local = (prop::array::uniform8(float()), mask.clone(), 0u8..22).prop_map(|(f, mask, frame)| {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: f[0],
            y: f[1],
            z: f[2],
            vx: f[3],
            vy: f[4],
            vz: f[5],
            yaw: f[6],
            yaw_rate: f[7],
            type_mask: PositionTargetTypemask::from_bits_retain(mask),
            coordinate_frame: MavFrame::from_u8(frame).unwrap_or(MavFrame::MAV_FRAME_LOCAL_NED),
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    });
    let global = (any::<i32>(), any::<i32>(), prop::array::uniform6(float()), mask, 0u8..12).prop_map(
        |(lat, lon, f, mask, frame)| {
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
                lat_int: if lat % 2 == 0 { 473_977_420 + lat % 100_000 } else { lat },
                lon_int: if lon % 2 == 0 { 85_455_940 + lon % 100_000 } else { lon },
                alt: f[0],
                vx: f[1],
                vy: f[2],
                vz: f[3],
                yaw: f[4],
                yaw_rate: f[5],
                type_mask: PositionTargetTypemask::from_bits_retain(mask),
                coordinate_frame: MavFrame::from_u8(frame).unwrap_or(MavFrame::MAV_FRAME_GLOBAL_INT),
                target_system: 1,
                target_component: 1,
                ..Default::default()
            })
        },
    );
    prop_oneof![2 => local, 1 => global]
}

/// Something a client does: send a message (from one of a few systems), or let time pass.
#[derive(Clone, Debug)]
enum Step {
    Send { system: u8, message: Box<MavMessage> },
    Fly { steps: u16 },
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        6 => (prop::sample::select(vec![255u8, 245, 123, 1]), message())
            .prop_map(|(system, message)| Step::Send { system, message: Box::new(message) }),
        1 => (1u16..400).prop_map(|steps| Step::Fly { steps }),
    ]
}

fn finite(v: &V3) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The targets of the phase are finite and within the bounds around home; offboard
/// velocities within the set-point limits.
fn phase_is_sane(phase: &Phase, home: &V3, limits: &VelocityLimits) -> Result<(), String> {
    let target = |p: &V3| bounds::check_target(p, home).map_err(|e| format!("{e}: {phase:?}"));
    match phase {
        Phase::Takeoff { target: t, yaw } | Phase::Hold { target: t, yaw } => {
            target(t)?;
            if !yaw.is_finite() {
                return Err(format!("yaw {yaw}"));
            }
        }
        Phase::Move { path, .. } | Phase::ReturnToLaunch { path, .. } => {
            target(&path.from)?;
            target(&path.to)?;
            if !(path.speed.is_finite() && path.speed <= bounds::MAX_CRUISE_SPEED) {
                return Err(format!("speed {}", path.speed));
            }
        }
        Phase::Land { x, y, .. } => target(&V3::new(*x, *y, 0.0))?,
        Phase::Offboard { setpoint, hold, .. } => {
            if let Some(h) = hold {
                target(h)?;
            }
            if let Some(sp) = setpoint {
                setpoint_is_sane(sp, home, limits)?;
            }
        }
        Phase::Disarmed | Phase::Idle | Phase::Follow { .. } | Phase::Mission { .. } => {}
    }
    Ok(())
}

fn setpoint_is_sane(sp: &Setpoint, home: &V3, limits: &VelocityLimits) -> Result<(), String> {
    let (position, velocity) = match sp {
        Setpoint::Position { position, velocity, .. } => (*position, *velocity),
        Setpoint::Attitude { euler, thrust } => {
            let ok = finite(euler) && thrust.is_finite();
            return if ok { Ok(()) } else { Err(format!("attitude {euler} {thrust}")) };
        }
    };
    if let Some(p) = position {
        bounds::check_target(&p, home).map_err(|e| format!("{e}: {sp:?}"))?;
    }
    let v = velocity.unwrap_or_default();
    let ok = finite(&v)
        && v.xy().norm() <= limits.horizontal + 1e-9
        && v.z <= limits.up + 1e-9
        && v.z >= -limits.down - 1e-9;
    if ok {
        Ok(())
    } else {
        Err(format!("velocity {v}"))
    }
}

fn hover() -> Measurement {
    Measurement { position: V3::new(0.0, 0.0, 2.5), ..Default::default() }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, max_shrink_iters: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_client_input_never_panics_nor_yields_a_wild_set_point(steps in prop::collection::vec(step(), 1..60)) {
        let mut params = ParamStore::default();
        params.set(Param::SYSID_MYGCS_2, 245.0).unwrap();
        let mut pilot = Pilot::new(params, Default::default());
        let mut gs = GroundStation::new(Personality::Px4, Home::default(), std::env::temp_dir().join("never-written.params"));
        let route = Route { link: LinkId::Udp(0), peer: SocketAddr::from(([127, 0, 0, 1], 14550)) };
        // Flying: armed, taken off to 2.5 m, holding.
        let mut t_us = 0u64;
        pilot.step(t_us, &hover());
        pilot.apply(&autopilot::flight::Action::Arm).unwrap();
        pilot.apply(&autopilot::flight::Action::Takeoff { altitude: 2.5 }).unwrap();
        for _ in 0..10 {
            t_us += 1_000;
            pilot.step(t_us, &hover());
        }
        for (k, s) in steps.iter().enumerate() {
            match s {
                Step::Send { system, message } => {
                    let header = MavHeader { system_id: u32::from(*system), component_id: 190, sequence: k as u8 };
                    gs.clock += std::time::Duration::from_millis(10);
                    let out = gs.handle(&mut pilot, Incoming::message(route, header, (**message).clone()));
                    // Effects are file work the shell would do: none is performed here.
                    prop_assert!(out.frames.len() < 10_000);
                }
                Step::Fly { steps } => {
                    for _ in 0..*steps {
                        t_us += 1_000;
                        let act = pilot.step(t_us, &hover());
                        let ok = match act {
                            Actuation::Off => true,
                            Actuation::Motors(m) => m.iter().all(|u| u.is_finite() && (0.0..=1.0).contains(u)),
                            Actuation::Wrench { thrust, torque } => thrust.is_finite() && torque.iter().all(|x| x.is_finite()),
                        };
                        prop_assert!(ok, "actuation {act:?}");
                        if let Some(o) = pilot.last_output {
                            prop_assert!(finite(&o.torque) && o.thrust.is_finite() && finite(&o.rate_command), "{o:?}");
                            let p = pilot.params();
                            let max = [Param::MC_ROLLRATE_MAX, Param::MC_PITCHRATE_MAX, Param::MC_YAWRATE_MAX]
                                .map(|m| p.get(m).to_radians() + 1e-9);
                            prop_assert!(o.rate_command.iter().zip(max).all(|(r, m)| r.abs() <= m), "ν2d {}", o.rate_command);
                        }
                    }
                }
            }
            let limits = VelocityLimits {
                horizontal: pilot.params().get(Param::MPC_XY_VEL_MAX),
                up: pilot.params().get(Param::MPC_Z_VEL_MAX_UP),
                down: pilot.params().get(Param::MPC_Z_VEL_MAX_DN),
            };
            if let Err(why) = phase_is_sane(&pilot.phase(), &pilot.home(), &limits) {
                prop_assert!(false, "after {s:?}: {why}");
            }
        }
    }
}
