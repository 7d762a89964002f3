//! Accounts and credentials: argon2 password hashes, API tokens (shown once,
//! stored as SHA-256), cookie sessions, and the [`Principal`] extractor that
//! every protected handler takes.
//!
//! CSRF: the session cookie is `SameSite=Strict` and `HttpOnly`, and a request
//! authenticated by cookie with an unsafe method must also carry the header
//! `X-Requested-With: vibrolab`, which a cross-site form cannot send and a
//! cross-site script cannot add without a CORS preflight this server never grants.

pub mod access;

use argon2::Argon2;
use argon2::password_hash::{PasswordHash, PasswordHasher, PasswordVerifier, SaltString};
use axum::http::header;
use axum::http::request::Parts;
use base64::Engine;
use rand::RngCore;

use crate::domain::Role;
use crate::error::ApiError;

/// Name of the browser session cookie.
pub const SESSION_COOKIE: &str = "vibrolab_session";
/// Header a cookie-authenticated unsafe request must carry (CSRF defence).
pub const CSRF_HEADER: &str = "x-requested-with";
/// Expected value of [`CSRF_HEADER`].
pub const CSRF_VALUE: &str = "vibrolab";
/// Lifetime of a browser session.
pub const SESSION_HOURS: i64 = 12;

/// How the caller authenticated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Credential {
    /// `Authorization: Bearer <token>`.
    Token,
    /// The session cookie.
    Cookie,
}

/// The authenticated caller.
#[derive(Debug, Clone)]
pub struct Principal {
    /// User id.
    pub user_id: i64,
    /// Username.
    pub username: String,
    /// Platform role.
    pub role: Role,
    /// How they authenticated.
    pub credential: Credential,
}

impl Principal {
    /// True for admins.
    pub fn is_admin(&self) -> bool {
        self.role == Role::Admin
    }
}

/// Hashes a password with argon2id (default parameters, random salt). CPU-heavy:
/// call from a blocking thread.
pub fn hash_password(password: &str) -> Result<String, ApiError> {
    let mut salt = [0u8; 16];
    rand::rng().fill_bytes(&mut salt);
    let salt = SaltString::encode_b64(&salt).map_err(ApiError::internal)?;
    Argon2::default()
        .hash_password(password.as_bytes(), &salt)
        .map(|h| h.to_string())
        .map_err(ApiError::internal)
}

/// Verifies a password against an argon2 hash. CPU-heavy: call from a blocking thread.
pub fn verify_password(password: &str, hash: &str) -> bool {
    PasswordHash::new(hash)
        .map(|parsed| {
            Argon2::default()
                .verify_password(password.as_bytes(), &parsed)
                .is_ok()
        })
        .unwrap_or(false)
}

/// Checks a new password's strength, naming the field.
pub fn check_password_policy(password: &str) -> Result<(), ApiError> {
    if password.chars().count() < 10 {
        return Err(ApiError::validation(
            "password",
            "must be at least 10 characters",
        ));
    }
    if password.len() > 1024 {
        return Err(ApiError::validation(
            "password",
            "must be at most 1024 bytes",
        ));
    }
    Ok(())
}

/// A fresh random secret with a readable prefix (`vlt_` tokens, `vls_` sessions).
pub fn new_secret(prefix: &str) -> String {
    let mut bytes = [0u8; 32];
    rand::rng().fill_bytes(&mut bytes);
    format!(
        "{prefix}{}",
        base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(bytes)
    )
}

pub use crate::store::digest::sha256_hex as secret_hash;

/// A random password for the first admin when none is configured.
pub fn generate_password() -> String {
    let mut bytes = [0u8; 18];
    rand::rng().fill_bytes(&mut bytes);
    base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(bytes)
}

pub(crate) fn bearer(parts: &Parts) -> Option<&str> {
    let value = parts.headers.get(header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, token) = value.split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

/// The value of the session cookie, if the request carries one.
pub fn session_cookie(parts: &Parts) -> Option<&str> {
    parts
        .headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == SESSION_COOKIE)
        .map(|(_, v)| v)
}

/// Limits failed sign-ins per username: after [`LoginLimiter::MAX_FAILURES`] failures
/// within [`LoginLimiter::WINDOW`], further attempts are refused until the window passes.
#[derive(Debug, Default)]
pub struct LoginLimiter {
    failures: std::sync::Mutex<std::collections::HashMap<String, (u32, std::time::Instant)>>,
}

impl LoginLimiter {
    /// Failures allowed per window.
    pub const MAX_FAILURES: u32 = 5;
    /// The window.
    pub const WINDOW: std::time::Duration = std::time::Duration::from_secs(60);

    /// Whether an attempt for `username` may proceed.
    pub fn allow(&self, username: &str) -> bool {
        let Ok(mut map) = self.failures.lock() else {
            return true;
        };
        match map.get(username) {
            Some((n, since)) if since.elapsed() < Self::WINDOW => *n < Self::MAX_FAILURES,
            Some(_) => {
                map.remove(username);
                true
            }
            None => true,
        }
    }

    /// Records a failed attempt.
    pub fn failed(&self, username: &str) {
        if let Ok(mut map) = self.failures.lock() {
            if map.len() > 100_000 {
                map.retain(|_, (_, since)| since.elapsed() < Self::WINDOW);
            }
            let entry = map
                .entry(username.to_string())
                .or_insert((0, std::time::Instant::now()));
            if entry.1.elapsed() >= Self::WINDOW {
                *entry = (0, std::time::Instant::now());
            }
            entry.0 += 1;
        }
    }

    /// Clears the failures after a successful sign-in.
    pub fn succeeded(&self, username: &str) {
        if let Ok(mut map) = self.failures.lock() {
            map.remove(username);
        }
    }
}
