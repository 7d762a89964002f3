//! Who may do what in a study. Admins may do everything. Others see a study only
//! as members (a non-member gets 404, never learning it exists); writing needs a
//! researcher account that is a researcher member of the study; students write
//! nothing but their own tokens.

use crate::db::{self, Db};
use crate::domain::{Role, StudyRole};
use crate::error::ApiError;

use super::Principal;

/// The access a request needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Read the study's data.
    Read,
    /// Change the study's data.
    Write,
}

/// Checks `principal` has `need` on study `study_id`; `what` names the resource for a 404.
pub async fn check_study(
    db: &Db,
    principal: &Principal,
    study_id: i64,
    need: Need,
    what: &str,
) -> Result<(), ApiError> {
    if principal.is_admin() {
        return if db::studies::exists(db, study_id).await? {
            Ok(())
        } else {
            Err(ApiError::not_found(what))
        };
    }
    let member = db::studies::member_role(db, study_id, principal.user_id).await?;
    match (need, member) {
        (_, None) => Err(ApiError::not_found(what)),
        (Need::Read, Some(_)) => Ok(()),
        (Need::Write, Some(StudyRole::Researcher)) if principal.role == Role::Researcher => Ok(()),
        (Need::Write, Some(_)) => Err(ApiError::forbidden("your role in this study is read-only")),
    }
}

/// Requires an admin.
pub fn require_admin(principal: &Principal) -> Result<(), ApiError> {
    if principal.is_admin() {
        Ok(())
    } else {
        Err(ApiError::forbidden("only an admin may do this"))
    }
}

/// Requires an admin or a researcher (platform role), e.g. to create a study or a sensor.
pub fn require_researcher(principal: &Principal) -> Result<(), ApiError> {
    match principal.role {
        Role::Admin | Role::Researcher => Ok(()),
        Role::Student => Err(ApiError::forbidden("students have read-only access")),
    }
}
