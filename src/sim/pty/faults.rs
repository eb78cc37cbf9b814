//! Fault injection into the pty simulators (issue 4 item 8, issue 13): what goes wrong
//! ([`Fault`]) and when ([`Trigger`]), queued per simulator in a [`FaultQueue`] that the serve
//! loop of [`super::SimDevice`] consults. Reply faults change the next bytes the controller
//! sends (a reply, a move's completion, a status update), [`Fault::GoSilent`] mutes it for good,
//! and the port faults close the pty as an unplugged cable would. Sans-IO.

use std::time::Duration;

/// A fault to inject into a simulator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The next reply never comes.
    Silence,
    /// The next reply is replaced by these bytes.
    Garbage(Vec<u8>),
    /// Only the first n bytes of the next reply are sent.
    Truncate(usize),
    /// Byte n of the next reply is lost (its last byte when the reply is shorter).
    DropByte(usize),
    /// Byte `at` of the next reply (its last byte when the reply is shorter) is XORed with
    /// `mask`, as line noise would garble it.
    Garble {
        /// Index of the byte.
        at: usize,
        /// Bits to flip.
        mask: u8,
    },
    /// From now on the controller sends nothing at all, though it still reads and runs its
    /// moves, until [`super::SimDevice::recover`].
    GoSilent,
    /// The pty closes when the host next sends bytes, as if the cable were pulled: those bytes
    /// are never answered and the simulator stops serving.
    Unplug,
    /// The port vanishes this long after the next move starts.
    VanishMidMove(Duration),
    /// The drive is no longer connected (MPC-200 answers 'E' to change drive).
    UnplugDrive,
}

impl Fault {
    /// True for the faults that change one reply.
    fn changes_a_reply(&self) -> bool {
        matches!(
            self,
            Fault::Silence
                | Fault::Garbage(_)
                | Fault::Truncate(_)
                | Fault::DropByte(_)
                | Fault::Garble { .. }
        )
    }

    /// `out` (not empty) as this reply fault leaves it.
    fn corrupt(self, mut out: Vec<u8>) -> Vec<u8> {
        let last = out.len().saturating_sub(1);
        match self {
            Fault::Silence => Vec::new(),
            Fault::Garbage(g) => g,
            Fault::Truncate(n) => {
                out.truncate(n);
                out
            }
            Fault::DropByte(n) => {
                if !out.is_empty() {
                    out.remove(n.min(last));
                }
                out
            }
            Fault::Garble { at, mask } => {
                if let Some(b) = out.get_mut(at.min(last)) {
                    *b ^= mask;
                }
                out
            }
            Fault::GoSilent | Fault::Unplug | Fault::VanishMidMove(_) | Fault::UnplugDrive => out,
        }
    }
}

/// When an injected fault acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// From the moment it is injected: on the next reply, the next host bytes or the next
    /// move, whichever the fault acts on.
    Now,
    /// Once the simulator has received this many more host commands (their replies are sent
    /// unharmed); then as [`Trigger::Now`]. The MPC-200 counts commands, the BBD103 APT
    /// messages (its keep-alives included).
    AfterCommands(u64),
}

/// A queued fault and the command count from which it acts.
#[derive(Debug)]
struct Armed {
    fault: Fault,
    from_command: u64,
}

/// One simulator's faults in injection order, the commands it has received, and whether it
/// has gone silent.
#[derive(Debug, Default)]
pub struct FaultQueue {
    pending: Vec<Armed>,
    commands: u64,
    silent: bool,
}

impl FaultQueue {
    /// Queue `fault` to act as `trigger` says; each fault acts once.
    pub fn push(&mut self, fault: Fault, trigger: Trigger) {
        let from_command = match trigger {
            Trigger::Now => self.commands,
            Trigger::AfterCommands(n) => self.commands.saturating_add(n),
        };
        self.pending.push(Armed {
            fault,
            from_command,
        });
    }

    /// The controller has received `n` commands in all.
    pub fn set_commands(&mut self, n: u64) {
        self.commands = n;
    }

    /// Commands the controller has received in all.
    pub fn commands(&self) -> u64 {
        self.commands
    }

    /// Drop every queued fault and end [`Fault::GoSilent`]: the controller answers again.
    pub fn recover(&mut self) {
        self.pending.clear();
        self.silent = false;
    }

    /// The first due fault that `pick` selects, taken off the queue.
    fn take(&mut self, pick: impl Fn(&Fault) -> bool) -> Option<Fault> {
        let commands = self.commands;
        let i = self
            .pending
            .iter()
            .position(|a| a.from_command <= commands && pick(&a.fault))?;
        Some(self.pending.remove(i).fault)
    }

    /// Host bytes arrived: true when the drive is to be unplugged before they are handled.
    pub fn take_unplug_drive(&mut self) -> bool {
        self.take(|f| *f == Fault::UnplugDrive).is_some()
    }

    /// Host bytes arrived: true when the port is to close instead of handling them.
    pub fn take_unplug(&mut self) -> bool {
        self.take(|f| *f == Fault::Unplug).is_some()
    }

    /// A move runs: how long after now the port is to vanish, if a fault says so.
    pub fn take_vanish(&mut self) -> Option<Duration> {
        match self.take(|f| matches!(f, Fault::VanishMidMove(_))) {
            Some(Fault::VanishMidMove(after)) => Some(after),
            _ => None,
        }
    }

    /// `out`, the controller's next bytes (possibly none), as the due faults leave them.
    pub fn outgoing(&mut self, out: Vec<u8>) -> Vec<u8> {
        if self.take(|f| *f == Fault::GoSilent).is_some() {
            self.silent = true;
        }
        if self.silent {
            return Vec::new();
        }
        if out.is_empty() {
            return out;
        }
        match self.take(Fault::changes_a_reply) {
            Some(fault) => fault.corrupt(out),
            None => out,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reply_faults_change_one_reply_each_in_order() {
        let mut q = FaultQueue::default();
        q.push(Fault::DropByte(1), Trigger::Now);
        q.push(Fault::Garble { at: 9, mask: 0xFF }, Trigger::Now);
        q.push(Fault::Truncate(1), Trigger::Now);
        assert_eq!(q.outgoing(Vec::new()), Vec::<u8>::new());
        assert_eq!(q.outgoing(vec![1, 2, 3]), [1, 3]);
        assert_eq!(q.outgoing(vec![1, 2, 3]), [1, 2, 0xFC]);
        assert_eq!(q.outgoing(vec![1, 2, 3]), [1]);
        assert_eq!(q.outgoing(vec![1, 2, 3]), [1, 2, 3]);
    }

    #[test]
    fn after_commands_waits_for_that_many_more_commands() {
        let mut q = FaultQueue::default();
        q.set_commands(5);
        q.push(Fault::Silence, Trigger::AfterCommands(2));
        q.push(Fault::Unplug, Trigger::AfterCommands(3));
        q.set_commands(6);
        assert_eq!(q.outgoing(vec![7]), [7]);
        q.set_commands(7);
        assert!(!q.take_unplug());
        assert_eq!(q.outgoing(vec![7]), Vec::<u8>::new());
        q.set_commands(8);
        assert!(q.take_unplug());
        assert!(!q.take_unplug());
    }

    #[test]
    fn going_silent_lasts_until_recovery() {
        let mut q = FaultQueue::default();
        q.push(Fault::GoSilent, Trigger::Now);
        q.push(Fault::Truncate(0), Trigger::AfterCommands(9));
        for _ in 0..3 {
            assert!(q.outgoing(vec![1]).is_empty());
        }
        q.recover();
        q.set_commands(20);
        assert_eq!(q.outgoing(vec![1]), [1]);
    }
}
