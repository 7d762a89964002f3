// What every page may ask of the shell, without importing it: the signed-in user
// and a cleanup to run when the route changes. app.js sets both; pages read them.

let me = null;
let cleanup = null;

/** The signed-in user (`GET /me`), or null before sign-in. */
export const currentUser = () => me;

/** Set by the shell on every route. */
export function setCurrentUser(user) {
  me = user;
}

/** Pages that hold resources (WebSockets) register a cleanup run on the next route. */
export function onLeave(fn) {
  cleanup = fn;
}

/** Runs the leaving page's cleanup, once. */
export function leavePage() {
  const fn = cleanup;
  cleanup = null;
  if (!fn) return;
  try {
    fn();
  } catch {
    /* the page is gone either way */
  }
}
