//! Faults asked for in words (issue 13 item 1): `microinject sim-devices --fault SPEC` at start
//! and one SPEC per line on its standard input while it serves, so a tester can make a running
//! simulator misbehave under the real app. Sans-IO: [`parse_fault_request`] only reads text.
//!
//! A SPEC is `DEVICE FAULT [ARGS] [after N]`, DEVICE `mpc200` or `bbd103`:
//!
//! | FAULT | acts like |
//! |---|---|
//! | `silence` | the next reply never comes ([`Fault::Silence`]) |
//! | `garbage HEX…` | the next reply is these bytes, e.g. `garbage ff 00 41` |
//! | `truncate N` | only the first N bytes of the next reply |
//! | `drop-byte N` | byte N of the next reply is lost |
//! | `garble N MASK` | byte N of the next reply XOR MASK (hex, e.g. `0x20`) |
//! | `go-silent` | the controller answers nothing until `recover` |
//! | `unplug` | the pty closes when the host next writes |
//! | `vanish-mid-move MS` | the port vanishes MS milliseconds into the next move |
//! | `unplug-drive` | the MPC-200's drive is disconnected ('E' to change drive) |
//! | `recover` | drop the queued faults, answer again |
//!
//! `after N` delays the fault until N more host commands have been answered unharmed.

use super::faults::{Fault, Trigger};
use std::time::Duration;

/// Which simulator a request is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimController {
    /// The Sutter MPC-200 simulator.
    Mpc200,
    /// The Thorlabs BBD103 simulator.
    Bbd103,
}

/// What a request asks of one simulator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FaultAction {
    /// Queue this fault with this trigger.
    Inject(Fault, Trigger),
    /// Drop the queued faults and answer again.
    Recover,
}

/// One parsed request: a simulator and what to do to it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaultRequest {
    /// The simulator.
    pub controller: SimController,
    /// The fault to queue, or recover.
    pub action: FaultAction,
}

/// Parses one SPEC (see the module documentation); the error says what is wrong with it.
pub fn parse_fault_request(spec: &str) -> Result<FaultRequest, String> {
    let mut words: Vec<&str> = spec.split_whitespace().collect();
    let trigger = match words.as_slice() {
        [.., "after", n] => {
            let n = number(n, "after")?;
            words.truncate(words.len() - 2);
            Trigger::AfterCommands(n)
        }
        _ => Trigger::Now,
    };
    let (device, fault, args) = match words.as_slice() {
        [device, fault, args @ ..] => (*device, *fault, args),
        _ => return Err(format!("'{spec}': expected DEVICE FAULT [ARGS] [after N]")),
    };
    let controller = match device.to_ascii_lowercase().as_str() {
        "mpc200" | "mpc-200" => SimController::Mpc200,
        "bbd103" => SimController::Bbd103,
        other => return Err(format!("'{other}': the simulators are mpc200 and bbd103")),
    };
    let action = match (fault, args) {
        ("recover", []) => FaultAction::Recover,
        _ => FaultAction::Inject(parse_fault(fault, args)?, trigger),
    };
    if action == FaultAction::Recover && trigger != Trigger::Now {
        return Err("recover acts at once: drop 'after N'".into());
    }
    Ok(FaultRequest { controller, action })
}

fn parse_fault(fault: &str, args: &[&str]) -> Result<Fault, String> {
    let one = |what: &str| match args {
        [n] => number(n, what),
        _ => Err(format!("{fault} takes one number, got {}", args.len())),
    };
    Ok(match fault {
        "silence" if args.is_empty() => Fault::Silence,
        "go-silent" if args.is_empty() => Fault::GoSilent,
        "unplug" if args.is_empty() => Fault::Unplug,
        "unplug-drive" if args.is_empty() => Fault::UnplugDrive,
        "garbage" if !args.is_empty() => Fault::Garbage(
            args.iter()
                .map(|b| hex_byte(b))
                .collect::<Result<Vec<u8>, String>>()?,
        ),
        "truncate" => Fault::Truncate(to_usize(one("truncate")?)),
        "drop-byte" => Fault::DropByte(to_usize(one("drop-byte")?)),
        "vanish-mid-move" => Fault::VanishMidMove(Duration::from_millis(one("vanish-mid-move")?)),
        "garble" => match args {
            [at, mask] => Fault::Garble {
                at: to_usize(number(at, "garble")?),
                mask: hex_byte(mask)?,
            },
            _ => return Err("garble takes a byte index and a hex mask".into()),
        },
        "silence" | "go-silent" | "unplug" | "unplug-drive" => {
            return Err(format!("{fault} takes no arguments"));
        }
        "garbage" => return Err("garbage takes at least one hex byte".into()),
        other => {
            return Err(format!(
                "'{other}': faults are silence, garbage, truncate, drop-byte, garble, go-silent, unplug, vanish-mid-move, unplug-drive, recover"
            ));
        }
    })
}

fn number(word: &str, what: &str) -> Result<u64, String> {
    word.parse()
        .map_err(|_| format!("{what}: '{word}' is not a whole number"))
}

fn to_usize(n: u64) -> usize {
    usize::try_from(n).unwrap_or(usize::MAX)
}

fn hex_byte(word: &str) -> Result<u8, String> {
    let digits = word.trim_start_matches("0x").trim_start_matches("0X");
    u8::from_str_radix(digits, 16).map_err(|_| format!("'{word}' is not a hex byte"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inject(spec: &str) -> (SimController, Fault, Trigger) {
        match parse_fault_request(spec).unwrap() {
            FaultRequest {
                controller,
                action: FaultAction::Inject(f, t),
            } => (controller, f, t),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn every_fault_parses_with_its_arguments_and_trigger() {
        use SimController::*;
        assert_eq!(
            inject("mpc200 silence"),
            (Mpc200, Fault::Silence, Trigger::Now)
        );
        assert_eq!(
            inject("BBD103 garble 3 0x20 after 12"),
            (
                Bbd103,
                Fault::Garble { at: 3, mask: 0x20 },
                Trigger::AfterCommands(12)
            )
        );
        assert_eq!(
            inject("mpc200 garbage ff 00 41").1,
            Fault::Garbage(vec![0xFF, 0, 0x41])
        );
        assert_eq!(inject("mpc200 truncate 5").1, Fault::Truncate(5));
        assert_eq!(inject("mpc200 drop-byte 0").1, Fault::DropByte(0));
        assert_eq!(inject("bbd103 go-silent").1, Fault::GoSilent);
        assert_eq!(inject("bbd103 unplug").1, Fault::Unplug);
        assert_eq!(inject("mpc200 unplug-drive").1, Fault::UnplugDrive);
        assert_eq!(
            inject("mpc-200 vanish-mid-move 250").1,
            Fault::VanishMidMove(Duration::from_millis(250))
        );
        assert_eq!(
            parse_fault_request("bbd103 recover").unwrap().action,
            FaultAction::Recover
        );
    }

    #[test]
    fn bad_requests_say_what_is_wrong() {
        for (spec, says) in [
            ("", "expected DEVICE FAULT"),
            ("mpc200", "expected DEVICE FAULT"),
            ("esp300 silence", "the simulators are"),
            ("mpc200 melt", "faults are"),
            ("mpc200 truncate", "one number"),
            ("mpc200 truncate x", "not a whole number"),
            ("mpc200 garbage", "at least one hex byte"),
            ("mpc200 garbage zz", "not a hex byte"),
            ("mpc200 garble 1", "byte index and a hex mask"),
            ("mpc200 silence 3", "no arguments"),
            ("mpc200 silence after x", "not a whole number"),
            ("mpc200 recover after 2", "acts at once"),
        ] {
            let e = parse_fault_request(spec).unwrap_err();
            assert!(e.contains(says), "{spec:?}: {e}");
        }
    }
}
