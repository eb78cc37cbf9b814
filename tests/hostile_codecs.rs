//! Hostile bytes on both wire codecs (issue 13): the Sutter MPC-200 reply reader and reply
//! decoders, its host-side decoder (the simulator's), and the Thorlabs APT frame parser and
//! message decoder; then both drivers over a fake transport that answers with those bytes.
//!
//! Property tests (proptest): random bytes, truncated and oversized replies, wrong data lengths,
//! a valid reply split at every byte boundary (streaming gives the same result as whole),
//! garbage before a valid frame. Each asserts no panic, a typed error or the right decode, and
//! progress: a decoder either consumes input or waits for more, so no loop over it can spin.
//! 256 cases per property, 64 for the driver ones (which wait for deadlines); PROPTEST_CASES
//! overrides both.

use microinject::devices::DeviceError;
use microinject::devices::drivers::sutter_mpc200::codec::{
    COMPLETION, Calibrate, ChangeDrive, Command, DriveAnswer, DriveStatus, FastMove, Firmware,
    GetPosition, Home, Interrupt, MAX_MICROSTEPS, Microsteps, ReplyReader, StraightLineMove,
    WorkPosition,
};
use microinject::devices::drivers::sutter_mpc200::host_decoder::{HostCommand, HostDecoder};
use microinject::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use microinject::devices::drivers::thorlabs_apt::frame::{
    BAYS, Frame, FrameError, FrameParser, HOST, LONG_FLAG, MAX_DATA_LEN, RACK, Side,
    is_known_address,
};
use microinject::devices::drivers::thorlabs_apt::messages::{
    HwInfo, Message, StatusBlock, StopMode, VelParams,
};
use microinject::devices::drivers::thorlabs_apt::{Bbd103, Bbd103Config};
use microinject::devices::drivers::transport::Transport;
use microinject::devices::{Manipulator, XyStage};
use proptest::prelude::*;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// `default` cases, or PROPTEST_CASES when set.
fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    ProptestConfig::with_cases(cases)
}

/// Cut points (any values; taken modulo the length) → sorted chunk boundaries of `len` bytes.
fn boundaries(len: usize, cuts: &[usize]) -> Vec<usize> {
    let mut b: Vec<usize> = cuts.iter().map(|c| c % (len + 1)).collect();
    b.push(len);
    b.sort_unstable();
    b
}

/// `bytes` in the chunks `cuts` gives.
fn chunks<'a>(bytes: &'a [u8], cuts: &[usize]) -> Vec<&'a [u8]> {
    let mut at = 0;
    boundaries(bytes.len(), cuts)
        .into_iter()
        .map(|end| {
            let part = &bytes[at..end];
            at = end;
            part
        })
        .collect()
}

// ---------------------------------------------------------------- Sutter MPC-200

/// The 14-byte get-position reply `D xxxx yyyy zzzz 0D`.
fn position_reply(drive: u8, microsteps: [u32; 3]) -> Vec<u8> {
    let mut r = vec![drive];
    for m in microsteps {
        r.extend(m.to_le_bytes());
    }
    r.push(COMPLETION);
    r
}

/// `command`'s decoder on `bytes`: never panics; Ok only for a reply of the command's length
/// ending in 0x0D; an error always says why.
fn decodes_only_framed<C: Command>(command: &C, bytes: &[u8]) -> Result<(), TestCaseError> {
    match command.parse_response(bytes) {
        Ok(_) => {
            prop_assert_eq!(bytes.len(), command.reply_len(), "{}", C::NAME);
            prop_assert_eq!(bytes.last(), Some(&COMPLETION), "{}", C::NAME);
        }
        Err(e) => prop_assert!(!e.0.is_empty(), "{}: an error without a reason", C::NAME),
    }
    Ok(())
}

/// Every MPC-200 reply decoder on `bytes`.
fn every_decoder_on(bytes: &[u8], drive: u8, target: [Microsteps; 3]) -> Result<(), TestCaseError> {
    decodes_only_framed(&ChangeDrive { drive }, bytes)?;
    decodes_only_framed(&GetPosition, bytes)?;
    decodes_only_framed(&DriveStatus, bytes)?;
    decodes_only_framed(&Firmware, bytes)?;
    decodes_only_framed(&FastMove { target }, bytes)?;
    if let Some(straight) = StraightLineMove::new(drive, target) {
        decodes_only_framed(&straight, bytes)?;
    }
    decodes_only_framed(&Interrupt, bytes)?;
    decodes_only_framed(&Home, bytes)?;
    decodes_only_framed(&WorkPosition, bytes)?;
    decodes_only_framed(&Calibrate, bytes)
}

fn microsteps() -> impl Strategy<Value = [Microsteps; 3]> {
    prop::array::uniform3(0..=MAX_MICROSTEPS).prop_map(|a| a.map(Microsteps))
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn mpc200_decoders_take_any_bytes(
        bytes in prop::collection::vec(any::<u8>(), 0..40),
        drive in 1u8..=4,
        target in microsteps(),
    ) {
        every_decoder_on(&bytes, drive, target)?;
        let mut reader = ReplyReader::for_command(&GetPosition);
        reader.feed(&bytes);
        every_decoder_on(reader.reply(), drive, target)?;
    }

    #[test]
    fn mpc200_decoders_take_any_framed_reply(
        body in prop::collection::vec(any::<u8>(), 0..14),
        drive in 1u8..=4,
        target in microsteps(),
    ) {
        let mut bytes = body;
        bytes.push(COMPLETION);
        every_decoder_on(&bytes, drive, target)?;
    }

    /// A position reply outside the controller's 0..=400000 microsteps is not a position.
    #[test]
    fn mpc200_position_beyond_the_travel_is_refused(
        drive in 1u8..=4,
        steps in prop::array::uniform3(any::<u32>()),
    ) {
        let reply = position_reply(drive, steps);
        match GetPosition.parse_response(&reply) {
            Ok(p) => {
                prop_assert!(steps.iter().all(|&s| s <= MAX_MICROSTEPS), "{p:?} accepted");
                prop_assert_eq!(p.microsteps, steps.map(Microsteps));
            }
            Err(e) => {
                prop_assert!(steps.iter().any(|&s| s > MAX_MICROSTEPS), "{e}");
                prop_assert!(e.0.contains("400000"), "{e}");
            }
        }
    }

    /// The reader gives the same reply and excess whatever the chunking.
    #[test]
    fn mpc200_reply_reader_ignores_chunking(
        bytes in prop::collection::vec(any::<u8>(), 0..40),
        cuts in prop::collection::vec(any::<usize>(), 0..8),
        stray_i in any::<bool>(),
    ) {
        let whole_stream: Vec<u8> = if stray_i {
            std::iter::once(b'I').chain(bytes.iter().copied()).collect()
        } else {
            bytes.clone()
        };
        let mut whole = ReplyReader::for_command(&GetPosition);
        whole.feed(&whole_stream);
        let mut streamed = ReplyReader::for_command(&GetPosition);
        for part in chunks(&whole_stream, &cuts) {
            streamed.feed(part);
        }
        prop_assert_eq!(whole.reply(), streamed.reply());
        prop_assert_eq!(whole.excess(), streamed.excess());
        prop_assert_eq!(whole.is_complete(), streamed.is_complete());
        prop_assert_eq!(
            whole.reply().len()
                + whole.excess().len()
                + usize::from(whole_stream.first() == Some(&b'I')),
            whole_stream.len()
        );
    }

    /// A valid position reply (with or without the stray 'I') split at every byte boundary
    /// decodes to the position it carries; every strict prefix is incomplete and an error.
    #[test]
    fn mpc200_valid_reply_split_anywhere_decodes_the_same(
        drive in 1u8..=4,
        steps in prop::array::uniform3(0..=MAX_MICROSTEPS),
        stray_i in any::<bool>(),
    ) {
        let mut stream = position_reply(drive, steps);
        if stray_i {
            stream.insert(0, b'I');
        }
        let mut whole = ReplyReader::for_command(&GetPosition);
        prop_assert!(whole.feed(&stream));
        let expected = GetPosition
            .parse_response(whole.reply())
            .map_err(|e| TestCaseError::fail(e.0))?;
        prop_assert_eq!(expected.drive, drive);
        prop_assert_eq!(expected.microsteps, steps.map(Microsteps));
        for split in 0..=stream.len() {
            let mut r = ReplyReader::for_command(&GetPosition);
            let first = r.feed(&stream[..split]);
            prop_assert_eq!(first, split == stream.len(), "split at {}", split);
            if !first {
                prop_assert!(GetPosition.parse_response(r.reply()).is_err());
            }
            r.feed(&stream[split..]);
            prop_assert_eq!(GetPosition.parse_response(r.reply()), Ok(expected));
        }
    }

    /// Bytes past a reply are kept apart as excess and do not change it; a slice longer than
    /// the reply is refused by the decoder.
    #[test]
    fn mpc200_oversized_reply_keeps_the_excess_apart(
        drive in 1u8..=4,
        steps in prop::array::uniform3(0..=MAX_MICROSTEPS),
        extra in prop::collection::vec(any::<u8>(), 1..32),
    ) {
        let reply = position_reply(drive, steps);
        let mut stream = reply.clone();
        stream.extend(&extra);
        let mut r = ReplyReader::for_command(&GetPosition);
        prop_assert!(r.feed(&stream));
        prop_assert_eq!(r.reply(), &reply[..]);
        prop_assert_eq!(r.excess(), &extra[..]);
        prop_assert!(GetPosition.parse_response(&stream).is_err());
        let answer = ChangeDrive { drive }.parse_response(&[drive, COMPLETION, drive]);
        prop_assert!(answer.is_err());
    }

    /// Garbage before a change-drive answer: decoded only when the two bytes read are an
    /// answer, otherwise a typed error; never the drive asked for from garbage that is not it.
    #[test]
    fn mpc200_garbage_before_a_reply_is_an_error_or_the_bytes_read(
        garbage in prop::collection::vec(any::<u8>(), 1..16),
        drive in 1u8..=4,
    ) {
        let mut stream = garbage.clone();
        stream.extend([drive, COMPLETION]);
        let command = ChangeDrive { drive };
        let mut r = ReplyReader::for_command(&command);
        prop_assert!(r.feed(&stream));
        match command.parse_response(r.reply()) {
            Ok(DriveAnswer::Active(d)) => {
                prop_assert_eq!(d, drive);
                prop_assert_eq!(r.reply(), &[drive, COMPLETION][..]);
            }
            Ok(DriveAnswer::NotConnected) => prop_assert_eq!(r.reply()[0], b'E'),
            Err(e) => prop_assert!(!e.0.is_empty()),
        }
    }

    /// The controller-side decoder (the simulator's) takes any bytes in any chunking, yields
    /// the same commands either way, and at most one command per byte.
    #[test]
    fn mpc200_host_decoder_ignores_chunking(
        bytes in prop::collection::vec(any::<u8>(), 0..64),
        cuts in prop::collection::vec(any::<usize>(), 0..8),
    ) {
        let whole = HostDecoder::new().feed(&bytes);
        let mut d = HostDecoder::new();
        let streamed: Vec<HostCommand> =
            chunks(&bytes, &cuts).into_iter().flat_map(|p| d.feed(p)).collect();
        prop_assert_eq!(&whole, &streamed);
        prop_assert!(whole.len() <= bytes.len());
    }

    /// Every host command the driver sends decodes on the controller side, split anywhere.
    #[test]
    fn mpc200_host_commands_round_trip_split_anywhere(
        target in microsteps(),
        v in 0u8..=15,
        drive in 1u8..=4,
        split in any::<usize>(),
    ) {
        let straight = StraightLineMove::new(v, target).ok_or_else(|| TestCaseError::fail("v"))?;
        let cases: Vec<(Vec<u8>, HostCommand)> = vec![
            (FastMove { target }.to_bytes(), HostCommand::FastMove(target)),
            (straight.to_bytes(), HostCommand::StraightLine { v, target }),
            (ChangeDrive { drive }.to_bytes(), HostCommand::ChangeDrive(drive)),
            (GetPosition.to_bytes(), HostCommand::GetPosition),
            (Interrupt.to_bytes(), HostCommand::Interrupt),
        ];
        for (bytes, expected) in cases {
            let at = split % (bytes.len() + 1);
            let mut d = HostDecoder::new();
            let mut got = d.feed(&bytes[..at]);
            got.extend(d.feed(&bytes[at..]));
            prop_assert_eq!(got, vec![expected]);
            prop_assert!(!d.is_partial());
        }
    }
}

// ---------------------------------------------------------------- Thorlabs APT

/// Feed `bytes` and take every result, checking progress: each result consumed input.
fn drain(
    p: &mut FrameParser,
    bytes: &[u8],
) -> Result<Vec<Result<Frame, FrameError>>, TestCaseError> {
    p.feed(bytes);
    let mut out = Vec::new();
    loop {
        let before = p.pending().len();
        let Some(r) = p.next_frame() else {
            return Ok(out);
        };
        prop_assert!(
            p.pending().len() < before,
            "a result without consuming a byte"
        );
        out.push(r);
    }
}

/// Controller-side addresses: the rack and the three bays.
fn controller_addr() -> impl Strategy<Value = u8> {
    prop::sample::select(vec![RACK, BAYS[0], BAYS[1], BAYS[2]])
}

fn status_block() -> impl Strategy<Value = StatusBlock> {
    (any::<i32>(), any::<u16>(), any::<u32>()).prop_map(|(position, velocity, bits)| StatusBlock {
        position,
        velocity,
        bits,
    })
}

fn vel_params() -> impl Strategy<Value = VelParams> {
    (any::<i32>(), any::<i32>(), any::<i32>()).prop_map(
        |(min_velocity, acceleration, max_velocity)| VelParams {
            min_velocity,
            acceleration,
            max_velocity,
        },
    )
}

fn hw_info() -> impl Strategy<Value = HwInfo> {
    (
        any::<i32>(),
        "[A-Za-z0-9]{0,8}",
        any::<u16>(),
        any::<[u8; 4]>(),
    )
        .prop_map(|(serial, model, hw_type, firmware)| HwInfo {
            serial,
            model,
            hw_type,
            firmware,
        })
}

fn stop_mode() -> impl Strategy<Value = StopMode> {
    prop_oneof![Just(StopMode::Immediate), Just(StopMode::Profiled)]
}

/// Every message of PROTOCOLS.md's APT table, with `bay` and `state` bytes from `small`.
fn message_with(
    small: impl Strategy<Value = u8> + Clone + 'static,
) -> impl Strategy<Value = Message> {
    use Message::*;
    let a = controller_addr;
    prop_oneof![
        a().prop_map(|addr| HwReqInfo { addr }),
        (a(), hw_info()).prop_map(|(addr, info)| HwGetInfo { addr, info }),
        small.clone().prop_map(|bay| RackReqBayUsed { bay }),
        (small.clone(), small).prop_map(|(bay, state)| RackGetBayUsed { bay, state }),
        (a(), any::<bool>()).prop_map(|(addr, enable)| SetChanEnable { addr, enable }),
        a().prop_map(|addr| ReqChanEnable { addr }),
        (a(), any::<bool>()).prop_map(|(addr, enabled)| GetChanEnable { addr, enabled }),
        a().prop_map(|addr| StartUpdates { addr }),
        a().prop_map(|addr| StopUpdates { addr }),
        a().prop_map(|addr| AckStatus { addr }),
        a().prop_map(|addr| MoveHome { addr }),
        a().prop_map(|addr| MoveHomed { addr }),
        (a(), any::<i32>()).prop_map(|(addr, position)| MoveAbsolute { addr, position }),
        (a(), any::<i32>()).prop_map(|(addr, distance)| MoveRelative { addr, distance }),
        (a(), status_block()).prop_map(|(addr, status)| MoveCompleted { addr, status }),
        (a(), status_block()).prop_map(|(addr, status)| MoveStopped { addr, status }),
        (a(), stop_mode()).prop_map(|(addr, mode)| MoveStop { addr, mode }),
        a().prop_map(|addr| ReqStatusUpdate { addr }),
        (a(), status_block()).prop_map(|(addr, status)| StatusUpdate { addr, status }),
        a().prop_map(|addr| ReqStatusBits { addr }),
        (a(), any::<u32>()).prop_map(|(addr, bits)| StatusBits { addr, bits }),
        a().prop_map(|addr| ReqPosCounter { addr }),
        (a(), any::<i32>()).prop_map(|(addr, position)| PosCounter { addr, position }),
        (a(), vel_params()).prop_map(|(addr, params)| SetVelParams { addr, params }),
        a().prop_map(|addr| ReqVelParams { addr }),
        (a(), vel_params()).prop_map(|(addr, params)| GetVelParams { addr, params }),
    ]
}

/// Any message, any bay and state bytes.
fn message() -> impl Strategy<Value = Message> {
    message_with(any::<u8>())
}

/// Any message as the rig sends it: bay indices 0..=2, bay state 1 (occupied) or 2 (empty).
fn rig_message() -> impl Strategy<Value = Message> {
    message_with(0u8..=2)
}

/// The end that receives `m`: the host for replies, the controller for requests.
fn receiver(m: &Message) -> Side {
    if m.to_frame().dest() == HOST {
        Side::Host
    } else {
        Side::Controller
    }
}

fn side() -> impl Strategy<Value = Side> {
    prop_oneof![Just(Side::Either), Just(Side::Host), Just(Side::Controller)]
}

/// Bytes that are no APT address, with or without the long flag.
fn non_address() -> impl Strategy<Value = u8> {
    any::<u8>().prop_filter("an address", |&b| !is_known_address(b & !LONG_FLAG))
}

/// Long-message ids of the table and their data lengths.
const LONG_IDS: [(u16, usize); 10] = [
    (0x0006, 84),
    (0x0453, 6),
    (0x0448, 6),
    (0x0464, 14),
    (0x0466, 14),
    (0x0491, 14),
    (0x042A, 6),
    (0x0412, 6),
    (0x0413, 14),
    (0x0415, 14),
];

proptest! {
    #![proptest_config(config(256))]

    /// Random bytes in random chunks: the same results as fed whole (frames and errors alike),
    /// each result consumes input, and every frame decodes to a message, nothing or an error.
    #[test]
    fn apt_parser_takes_any_bytes_in_any_chunking(
        bytes in prop::collection::vec(any::<u8>(), 0..300),
        cuts in prop::collection::vec(any::<usize>(), 0..8),
        side in side(),
    ) {
        let mut whole = FrameParser::at(side);
        let whole_results = drain(&mut whole, &bytes)?;
        let mut streamed = FrameParser::at(side);
        let mut streamed_results = Vec::new();
        for part in chunks(&bytes, &cuts) {
            streamed_results.extend(drain(&mut streamed, part)?);
        }
        prop_assert_eq!(&whole_results, &streamed_results);
        prop_assert_eq!(whole.pending(), streamed.pending());
        prop_assert!(whole_results.len() <= bytes.len());
        for r in whole_results {
            match r {
                Ok(f) => {
                    prop_assert!(side.receives(f.dest(), f.src()), "{f:?} at {side:?}");
                    if let Err(e) = Message::from_frame(&f) {
                        prop_assert!(e.0.contains("message 0x"), "{e}");
                    }
                }
                Err(e) => prop_assert!(!e.0.is_empty()),
            }
        }
    }

    /// Random bytes shaped like headers (known addresses, small lengths) go deeper into the
    /// decoder: any frame decodes to a message, nothing, or an error naming the message id.
    #[test]
    fn apt_decoder_takes_any_frame(
        id in prop_oneof![any::<u16>(), prop::sample::select(LONG_IDS.map(|(id, _)| id).to_vec())],
        dest in controller_addr(),
        to_host in any::<bool>(),
        p in any::<[u8; 2]>(),
        data in prop::collection::vec(any::<u8>(), 0..100),
        long in any::<bool>(),
    ) {
        let (dest, src) = if to_host { (HOST, dest) } else { (dest, HOST) };
        let frame = if long {
            Frame::Long { id, dest, src, data }
        } else {
            Frame::Short { id, p1: p[0], p2: p[1], dest, src }
        };
        match Message::from_frame(&frame) {
            Ok(Some(m)) => prop_assert_eq!(m.to_frame().id(), id),
            Ok(None) => {}
            Err(e) => prop_assert!(e.0.contains(&format!("{id:#06x}")), "{e}"),
        }
    }

    /// A known long message with the wrong data length is a typed error naming its id.
    #[test]
    fn apt_wrong_data_length_is_an_error(
        which in 0..LONG_IDS.len(),
        len in 0usize..=MAX_DATA_LEN,
        addr in controller_addr(),
    ) {
        let (id, expected) = LONG_IDS[which];
        prop_assume!(len != expected);
        let frame = Frame::Long { id, dest: HOST, src: addr, data: vec![0x5A; len] };
        let mut p = FrameParser::new();
        let results = drain(&mut p, &frame.to_bytes())?;
        prop_assert_eq!(results.len(), 1);
        let decoded = results[0].clone().map_err(|e| TestCaseError::fail(e.0))?;
        let e = Message::from_frame(&decoded).err().ok_or_else(|| TestCaseError::fail("decoded"))?;
        prop_assert!(e.0.contains(&format!("{id:#06x}")) && e.0.contains("data bytes"), "{e}");
    }

    /// A header announcing more data than any APT message carries is garbage: an error, one
    /// byte dropped, and a valid frame after it still decodes.
    #[test]
    fn apt_oversized_length_is_garbage_and_the_parser_resynchronises(
        len in (MAX_DATA_LEN + 1)..=usize::from(u16::MAX),
        addr in controller_addr(),
        m in rig_message(),
    ) {
        let len = u16::try_from(len).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let [l0, l1] = len.to_le_bytes();
        let side = receiver(&m);
        let (dest, src) = if side == Side::Host { (HOST, addr) } else { (addr, HOST) };
        let mut stream = vec![0x12, 0x04, l0, l1, dest | LONG_FLAG, src];
        stream.extend(m.to_bytes());
        let mut p = FrameParser::at(side);
        let results = drain(&mut p, &stream)?;
        prop_assert!(matches!(results.first(), Some(Err(e)) if e.0.contains("implausible")));
        prop_assert_eq!(results.last(), Some(&Ok(m.to_frame())));
        prop_assert!(p.pending().is_empty());
    }

    /// Every table message split at every byte boundary decodes to itself, exactly once;
    /// every strict prefix is simply incomplete (no frame, no error).
    #[test]
    fn apt_valid_frame_split_anywhere_decodes_the_same(m in message()) {
        let bytes = m.to_bytes();
        for split in 0..=bytes.len() {
            let mut p = FrameParser::new();
            let first = drain(&mut p, &bytes[..split])?;
            if split < bytes.len() {
                prop_assert!(first.is_empty(), "prefix of {} bytes gave {:?}", split, first);
            }
            let mut all = first;
            all.extend(drain(&mut p, &bytes[split..])?);
            prop_assert_eq!(all.len(), 1);
            let frame = all[0].clone().map_err(|e| TestCaseError::fail(e.0))?;
            prop_assert_eq!(Message::from_frame(&frame), Ok(Some(m.clone())));
            prop_assert!(p.pending().is_empty());
        }
    }

    /// Bytes after a valid frame do not change it: the frame comes first, whatever follows.
    #[test]
    fn apt_bytes_after_a_frame_do_not_change_it(
        m in message(),
        extra in prop::collection::vec(any::<u8>(), 1..64),
    ) {
        let mut stream = m.to_bytes();
        stream.extend(&extra);
        let mut p = FrameParser::new();
        let results = drain(&mut p, &stream)?;
        prop_assert_eq!(results.first(), Some(&Ok(m.to_frame())));
    }

    /// Garbage (bytes that are no address) before a message as the rig sends it, at the end
    /// that receives it: the garbage is reported as errors, never turned into a frame, and the
    /// message then decodes.
    #[test]
    fn apt_garbage_before_a_frame_is_reported_then_the_frame_decodes(
        garbage in prop::collection::vec(non_address(), 1..40),
        m in rig_message(),
        cuts in prop::collection::vec(any::<usize>(), 0..4),
    ) {
        let mut stream = garbage.clone();
        stream.extend(m.to_bytes());
        let mut p = FrameParser::at(receiver(&m));
        let mut results = Vec::new();
        for part in chunks(&stream, &cuts) {
            results.extend(drain(&mut p, part)?);
        }
        let (last, before) = results.split_last().ok_or_else(|| TestCaseError::fail("nothing"))?;
        prop_assert_eq!(last, &Ok(m.to_frame()), "after {:?}", before);
        prop_assert!(!before.is_empty() && before.iter().all(Result::is_err), "{:?}", before);
        prop_assert!(p.pending().is_empty());
    }
}

// ---------------------------------------------------------------- the drivers

/// A fake port: each write is answered by `answer` (bytes queued for reading, at most `chunk`
/// per read); `purge_input` drops what is queued, as a real port does.
struct FakePort<F: FnMut(&[u8]) -> Vec<u8> + Send> {
    answer: F,
    inbox: VecDeque<u8>,
    chunk: usize,
}

impl<F: FnMut(&[u8]) -> Vec<u8> + Send> Transport for FakePort<F> {
    fn write_all(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        let reply = (self.answer)(bytes);
        self.inbox.extend(reply);
        Ok(())
    }

    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize> {
        if self.inbox.is_empty() {
            std::thread::sleep(timeout.min(Duration::from_millis(1)));
            return Ok(0);
        }
        let n = self.chunk.min(buf.len()).min(self.inbox.len());
        for slot in &mut buf[..n] {
            *slot = self.inbox.pop_front().unwrap_or(0);
        }
        Ok(n)
    }

    fn purge_input(&mut self) -> std::io::Result<()> {
        self.inbox.clear();
        Ok(())
    }

    fn pause(&mut self, _d: Duration) {}
}

/// The drivers' reply deadline in these tests.
const DEADLINE: Duration = Duration::from_millis(20);

/// `e` names `device` and `command`, and is a kind a bad reply can cause.
fn names_device_and_command(
    e: &DeviceError,
    device: &str,
    command: &str,
) -> Result<(), TestCaseError> {
    let text = e.to_string();
    prop_assert!(text.contains(device) && text.contains(command), "{text}");
    prop_assert!(
        matches!(
            e,
            DeviceError::Timeout { .. } | DeviceError::Protocol { .. }
        ),
        "{text}"
    );
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    /// The MPC-200 driver meets any reply to get position: a position only from a well-formed
    /// reply, else a timeout or protocol error naming the device and the command, within the
    /// deadline; the next get position, answered properly, works.
    #[test]
    fn mpc200_driver_meets_any_reply_within_its_deadline(
        hostile in prop::collection::vec(any::<u8>(), 0..40),
        chunk in 1usize..16,
        steps in prop::array::uniform3(0..=MAX_MICROSTEPS),
    ) {
        let mut writes = 0;
        let good = position_reply(1, steps);
        let (hostile_reply, good_reply) = (hostile.clone(), good.clone());
        let port = FakePort {
            answer: move |bytes: &[u8]| {
                writes += 1;
                match (writes, bytes.first()) {
                    (1, Some(0x49)) => vec![1, COMPLETION],
                    (2, _) => hostile_reply.clone(),
                    _ => good_reply.clone(),
                }
            },
            inbox: VecDeque::new(),
            chunk,
        };
        let config = Mpc200Config { reply_timeout: DEADLINE, ..Mpc200Config::default() };
        let mut d = Mpc200::connect(port, "MPC-200 fake".into(), config)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let t = Instant::now();
        let result = d.position_microsteps();
        prop_assert!(t.elapsed() < 5 * DEADLINE + Duration::from_millis(100), "{:?}", t.elapsed());
        let skip = usize::from(hostile.first() == Some(&b'I'));
        let read = &hostile[skip.min(hostile.len())..];
        match result {
            Ok(p) => {
                prop_assert!(read.len() >= 14);
                prop_assert_eq!(position_reply(read[0], p.map(|m| m.0)), &read[..14]);
            }
            Err(e) => names_device_and_command(&e, "MPC-200 fake", "get position")?,
        }
        prop_assert_eq!(d.position_um().map_err(|e| TestCaseError::fail(e.to_string()))?,
            steps.map(|s| Microsteps(s).um()));
    }

    /// The BBD103 driver meets any bytes in answer to a position request: the position only
    /// from two well-formed replies, else a timeout or protocol error naming the device and the
    /// command, within the deadline; the next request, answered properly, works.
    #[test]
    fn bbd103_driver_meets_any_reply_within_its_deadline(
        hostile in prop::collection::vec(any::<u8>(), 0..80),
        chunk in 1usize..32,
    ) {
        let mut parser = FrameParser::new();
        let mut armed = false;
        let port = FakePort {
            answer: move |bytes: &[u8]| {
                parser.feed(bytes);
                let mut out = Vec::new();
                while let Some(frame) = parser.next_frame() {
                    let Ok(Ok(Some(m))) = frame.map(|f| Message::from_frame(&f)) else { continue };
                    match m {
                        Message::RackReqBayUsed { bay } => {
                            out.extend(Message::RackGetBayUsed { bay, state: 1 }.to_bytes());
                        }
                        Message::ReqVelParams { addr } => {
                            let params = VelParams::default();
                            out.extend(Message::GetVelParams { addr, params }.to_bytes());
                            armed = addr == BAYS[1];
                        }
                        Message::ReqPosCounter { .. } if armed => {
                            armed = false;
                            out.extend(hostile.iter().copied());
                        }
                        Message::ReqPosCounter { addr } => {
                            out.extend(Message::PosCounter { addr, position: 20_000 }.to_bytes());
                        }
                        _ => {}
                    }
                }
                out
            },
            inbox: VecDeque::new(),
            chunk,
        };
        let config = Bbd103Config { reply_timeout: DEADLINE, ..Bbd103Config::default() };
        let mut d = Bbd103::connect(port, "BBD103 fake".into(), config)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let t = Instant::now();
        let result = d.position_um();
        prop_assert!(t.elapsed() < 5 * DEADLINE + Duration::from_millis(100), "{:?}", t.elapsed());
        if let Err(e) = result {
            names_device_and_command(&e, "BBD103 fake", "position counter")?;
        }
        let again = d.position_um().map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(again, [1000.0, 1000.0]);
    }
}
