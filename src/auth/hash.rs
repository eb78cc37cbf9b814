//! argon2id hashing for the users file (seed 001 login): hash new passwords, check stored PHC
//! strings, verify with equal cost whether or not the user exists.

use argon2::password_hash::{PasswordHash, PasswordHasher, PasswordVerifier, Salt, SaltString};
use argon2::{Algorithm, Argon2, Params};
use rand::TryRngCore;

use crate::auth::error::AuthError;

/// Hash of a random, forgotten password with the default argon2id parameters. Verifying an
/// unknown user against it costs as much as a real check, so timing does not reveal names.
pub(crate) const DUMMY_HASH: &str = "$argon2id$v=19$m=19456,t=2,p=1$gDamDf4YQy5/mY+31NACow$\
                                     bi4W/4RdwlnijFQlT1zpgtoV+zTS6Z83YhB45/nWg1U";

/// Most memory, in KiB, a stored hash may ask argon2 for: 256 MiB, 13 times the default. A
/// choice, not an argon2 limit: a users file asking for gigabytes or hours of hashing would stop
/// login (or the machine) at the first attempt.
const MAX_M_COST_KIB: u32 = 262_144;
/// Most passes a stored hash may ask for (the default is 2).
const MAX_T_COST: u32 = 8;
/// Most lanes a stored hash may ask for (the default is 1).
const MAX_P_COST: u32 = 8;

/// argon2id with default parameters and a fresh 16-byte salt from the OS, as a PHC string.
pub(crate) fn hash_password(password: &str) -> Result<String, AuthError> {
    let mut salt = [0u8; Salt::RECOMMENDED_LENGTH];
    rand::rngs::OsRng
        .try_fill_bytes(&mut salt)
        .map_err(|e| AuthError::Hash {
            message: format!("no random salt from the OS: {e}"),
        })?;
    let to_error = |e: argon2::password_hash::Error| AuthError::Hash {
        message: e.to_string(),
    };
    let salt = SaltString::encode_b64(&salt).map_err(to_error)?;
    let hash = Argon2::default()
        .hash_password(password.as_bytes(), &salt)
        .map_err(to_error)?;
    Ok(hash.to_string())
}

/// Accept only complete argon2id PHC strings whose parameters argon2 can use at a bounded cost
/// ([`MAX_M_COST_KIB`], [`MAX_T_COST`], [`MAX_P_COST`]); the error text never repeats the hash.
pub(crate) fn check_hash(phc: &str) -> Result<(), String> {
    let hash =
        PasswordHash::new(phc).map_err(|e| format!("password_hash is not a PHC string: {e}"))?;
    if hash.algorithm != Algorithm::Argon2id.ident() {
        return Err(format!(
            "password_hash must be argon2id, not {}",
            hash.algorithm
        ));
    }
    let params = Params::try_from(&hash)
        .map_err(|e| format!("password_hash has bad argon2 parameters: {e}"))?;
    let (m, t, p) = (params.m_cost(), params.t_cost(), params.p_cost());
    if m > MAX_M_COST_KIB || t > MAX_T_COST || p > MAX_P_COST {
        return Err(format!(
            "password_hash asks argon2 for m={m} KiB, t={t}, p={p}; at most m={MAX_M_COST_KIB}, \
             t={MAX_T_COST}, p={MAX_P_COST} are accepted"
        ));
    }
    if hash.salt.is_none() || hash.hash.is_none() {
        return Err("password_hash lacks its salt or its hash".into());
    }
    Ok(())
}

/// True if `password` matches `stored`; with no stored hash (unknown user) one check against
/// [`DUMMY_HASH`] still runs and the answer is false.
pub(crate) fn verify(stored: Option<&str>, password: &str) -> bool {
    let matches = |phc: &str| {
        PasswordHash::new(phc).is_ok_and(|hash| {
            Argon2::default()
                .verify_password(password.as_bytes(), &hash)
                .is_ok()
        })
    };
    match stored {
        Some(phc) => matches(phc),
        None => {
            // Pay the cost of a real check, then answer no whatever the password.
            std::hint::black_box(matches(DUMMY_HASH));
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dummy_hash_costs_what_a_real_check_costs() {
        assert_eq!(check_hash(DUMMY_HASH), Ok(()));
        let dummy = PasswordHash::new(DUMMY_HASH).expect("the dummy hash is a valid PHC string");
        let params = Params::try_from(&dummy).expect("argon2 accepts the dummy's parameters");
        let cost = |p: &Params| (p.m_cost(), p.t_cost(), p.p_cost());
        assert_eq!(cost(&params), cost(&Params::default()));
    }

    #[test]
    fn fresh_hashes_verify_and_are_salted() {
        let first = hash_password("micro-needle").expect("hashing works");
        let second = hash_password("micro-needle").expect("hashing works");
        assert_ne!(first, second, "a random salt each time");
        assert_eq!(check_hash(&first), Ok(()));
        assert!(verify(Some(&first), "micro-needle"));
        assert!(!verify(Some(&first), "micro-needlE"));
        assert!(!verify(None, "micro-needle"));
    }
}
