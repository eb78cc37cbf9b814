//! APT framing (PROTOCOLS.md "Thorlabs APT protocol": APT Host-Controller Communications
//! Protocol issue 20; thorlabs-apt-protocol's unpacker). A 6-byte header, short
//! `id(u16 LE) p1 p2 dest src` or long `id(u16 LE) len(u16 LE) dest|0x80 src` + `len` bytes.
//! [`FrameParser`] takes bytes in any chunking and never panics. Sans-IO.

/// The host's address.
pub const HOST: u8 = 0x01;
/// The rack (motherboard) address.
pub const RACK: u8 = 0x11;
/// The bay addresses of a BBD10x rack; each bay is one channel (channel ident always 1).
pub const BAYS: [u8; 3] = [0x21, 0x22, 0x23];
/// The channel ident of a BBD10x bay: always 1.
pub const CHANNEL: u16 = 1;
/// Flag on the destination byte of a long message.
pub const LONG_FLAG: u8 = 0x80;
/// Longest data block accepted. PROTOCOLS.md gives no maximum; its longest message
/// (HW_GET_INFO) carries 84 bytes, so a larger length is taken as garbage (a choice, not a
/// documented limit).
pub const MAX_DATA_LEN: usize = 255;

/// One APT message on the wire.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Frame {
    /// Header-only message with two parameter bytes.
    Short {
        /// Message id.
        id: u16,
        /// First parameter byte.
        p1: u8,
        /// Second parameter byte.
        p2: u8,
        /// Destination address.
        dest: u8,
        /// Source address.
        src: u8,
    },
    /// Header plus data block.
    Long {
        /// Message id.
        id: u16,
        /// Destination address, without the long flag.
        dest: u8,
        /// Source address.
        src: u8,
        /// The data block.
        data: Vec<u8>,
    },
}

impl Frame {
    /// The message id.
    pub fn id(&self) -> u16 {
        match self {
            Frame::Short { id, .. } | Frame::Long { id, .. } => *id,
        }
    }

    /// The source address.
    pub fn src(&self) -> u8 {
        match self {
            Frame::Short { src, .. } | Frame::Long { src, .. } => *src,
        }
    }

    /// The destination address (without the long flag).
    pub fn dest(&self) -> u8 {
        match self {
            Frame::Short { dest, .. } | Frame::Long { dest, .. } => *dest,
        }
    }

    /// The bytes on the wire.
    pub fn to_bytes(&self) -> Vec<u8> {
        match self {
            Frame::Short {
                id,
                p1,
                p2,
                dest,
                src,
            } => {
                let [a, b] = id.to_le_bytes();
                vec![a, b, *p1, *p2, *dest, *src]
            }
            Frame::Long {
                id,
                dest,
                src,
                data,
            } => {
                let [a, b] = id.to_le_bytes();
                let [l0, l1] = (data.len() as u16).to_le_bytes();
                let mut out = vec![a, b, l0, l1, dest | LONG_FLAG, *src];
                out.extend_from_slice(data);
                out
            }
        }
    }
}

/// True for an address named in PROTOCOLS.md (host, rack, bays).
pub fn is_known_address(a: u8) -> bool {
    a == HOST || is_controller_address(a)
}

/// True for the rack or a bay: the controller's end of every message.
pub fn is_controller_address(a: u8) -> bool {
    a == RACK || BAYS.contains(&a)
}

/// The end of the link a parser listens at, which fixes the direction of what it can receive.
/// Every APT message runs between the host and the rack or a bay ("replies swap src/dest"), so
/// a header whose two ends are not the host and a controller address is garbage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Side {
    /// Either end (tools and tests): host → controller and controller → host alike.
    #[default]
    Either,
    /// The host (the driver): messages from the rack or a bay to the host only.
    Host,
    /// The controller (the simulator): messages from the host to the rack or a bay only.
    Controller,
}

impl Side {
    /// True when a message from `src` to `dest` can arrive at this end.
    pub fn receives(self, dest: u8, src: u8) -> bool {
        let to_host = dest == HOST && is_controller_address(src);
        let from_host = src == HOST && is_controller_address(dest);
        match self {
            Side::Either => to_host || from_host,
            Side::Host => to_host,
            Side::Controller => from_host,
        }
    }
}

/// Bytes that cannot start a frame: addresses that make no message to this end, or an
/// implausible length.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("garbage on the APT link: {0}")]
pub struct FrameError(pub String);

/// Splits a byte stream into frames. On a bad header it reports an error and drops one byte,
/// so it resynchronises on the next plausible header; what is plausible depends on the
/// [`Side`] it listens at (a parser at the host takes no header addressed to a bay, which
/// would swallow the bytes of the next real reply).
#[derive(Clone, Debug, Default)]
pub struct FrameParser {
    buf: Vec<u8>,
    side: Side,
}

impl FrameParser {
    /// An empty parser that takes messages in either direction.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty parser listening at `side`.
    pub fn at(side: Side) -> Self {
        Self {
            buf: Vec::new(),
            side,
        }
    }

    /// Append received bytes.
    pub fn feed(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes held that do not yet form a frame.
    pub fn pending(&self) -> &[u8] {
        &self.buf
    }

    /// The next complete frame, an error for a bad header, or None when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        let h: [u8; 6] = self.buf.get(..6)?.try_into().ok()?;
        let id = u16::from_le_bytes([h[0], h[1]]);
        let long = h[4] & LONG_FLAG != 0;
        let (dest, src) = (h[4] & !LONG_FLAG, h[5]);
        if !self.side.receives(dest, src) {
            self.buf.remove(0);
            let expected = match self.side {
                Side::Either => "between the host and the rack or a bay",
                Side::Host => "to the host from the rack or a bay",
                Side::Controller => "from the host to the rack or a bay",
            };
            return Some(Err(FrameError(format!(
                "header {} is no message {expected}",
                super::super::hex(&h)
            ))));
        }
        if !long {
            self.buf.drain(..6);
            let (p1, p2) = (h[2], h[3]);
            return Some(Ok(Frame::Short {
                id,
                p1,
                p2,
                dest,
                src,
            }));
        }
        let len = usize::from(u16::from_le_bytes([h[2], h[3]]));
        if len > MAX_DATA_LEN {
            self.buf.remove(0);
            return Some(Err(FrameError(format!("data length {len} is implausible"))));
        }
        if self.buf.len() < 6 + len {
            return None;
        }
        let data = self.buf[6..6 + len].to_vec();
        self.buf.drain(..6 + len);
        Some(Ok(Frame::Long {
            id,
            dest,
            src,
            data,
        }))
    }
}
