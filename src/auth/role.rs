//! What a logged-in user may do (seed 001: until someone logs in, essential buttons stay
//! disabled; issue 10 item 7: roles mean something). [`may`] is the one table of who may do
//! what.

use std::fmt;
use std::str::FromStr;

/// A user's role, as written in the users file (`"admin"` or `"operator"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Runs the rig, manages users and edits the default parameters.
    Admin,
    /// Runs the rig: jogs, calibrates, teaches B, starts and stops injections.
    Operator,
}

/// Something only some roles may do; [`may`] says who.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Permission {
    /// Add and remove users in the app's Users window. At the shell, `microinject user
    /// add | remove` needs no login: whoever may write the users file manages it.
    ManageUsers,
    /// Save the default parameter files the app loads at start (the recognition parameters).
    EditDefaults,
    /// Move the rig: jog, calibrate, teach, Auto microinjection, `microinject batch | calibrate`.
    RunRig,
}

/// Whether `role` may do `what`: an admin may do everything, an operator only runs the rig.
pub fn may(role: Role, what: Permission) -> bool {
    match (role, what) {
        (Role::Admin, _) => true,
        (Role::Operator, Permission::RunRig) => true,
        (Role::Operator, Permission::ManageUsers | Permission::EditDefaults) => false,
    }
}

impl Role {
    /// The word used in the users file and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Admin => "admin",
            Role::Operator => "operator",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A role word that is neither `admin` nor `operator`.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown role \"{given}\": use \"admin\" or \"operator\"")]
pub struct UnknownRole {
    /// What was written.
    pub given: String,
}

impl FromStr for Role {
    type Err = UnknownRole;

    fn from_str(word: &str) -> Result<Self, Self::Err> {
        match word {
            "admin" => Ok(Role::Admin),
            "operator" => Ok(Role::Operator),
            other => Err(UnknownRole {
                given: other.to_owned(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn role_words_round_trip_and_others_are_refused() {
        for role in [Role::Admin, Role::Operator] {
            assert_eq!(role.to_string().parse(), Ok(role));
        }
        let refused = "Admin".parse::<Role>();
        assert_eq!(
            refused,
            Err(UnknownRole {
                given: "Admin".into()
            })
        );
    }

    #[test]
    fn admins_may_everything_operators_only_run_the_rig() {
        use Permission::*;
        let table = [
            (Role::Admin, ManageUsers, true),
            (Role::Admin, EditDefaults, true),
            (Role::Admin, RunRig, true),
            (Role::Operator, ManageUsers, false),
            (Role::Operator, EditDefaults, false),
            (Role::Operator, RunRig, true),
        ];
        for (role, what, allowed) in table {
            assert_eq!(may(role, what), allowed, "{role} {what:?}");
        }
    }
}
