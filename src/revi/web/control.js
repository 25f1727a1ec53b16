// The page's decision loop: a port of revi.control's Controller as `revi play` runs it
// (a time budget, AIMD on theta with the ceiling, a moving average of the measured
// client time, the resource adapter, water-filling over the prefixes of the mode's
// order). tests/web/control.test.mjs replays a trace the Python Controller decided and
// gets the same split and theta in every interval.

export const MODE_ORDER = { "client-foreground": "nearest-first", "client-background": "farthest-first" };
const ALPHA = 0.1; // AIMD's additive step and multiplicative factor: the paper's
const BETA = 0.9;
const THETA_MIN = 1e-3;
const THETA_MAX = 2.0;
const WINDOW = 4; // intervals the moving average holds
const ADAPT_RATE = 0.3;

/** Estimates ({id, distance, c, b_vid, b_enc, background}) in the order the client
 * takes them: by distance (nearest or farthest first), ties by id. */
export function ordered(estimates, order) {
  const sign = order === "nearest-first" ? 1 : -1;
  return [...estimates].sort((a, b) => sign * a.distance - sign * b.distance || (a.id < b.id ? -1 : a.id > b.id ? 1 : 0));
}

function prefixSplit(sequence, k, order) {
  const client = sequence.slice(0, k);
  const server = sequence.slice(k);
  return {
    client: client.map((e) => e.id),
    server: server.map((e) => e.id),
    predictedC: client.reduce((s, e) => s + e.c, 0),
    predictedKbps: client.reduce((s, e) => s + e.b_enc, 0) + server.reduce((s, e) => s + e.b_vid, 0),
    order,
  };
}

/** Algorithm 1: take assets in order while the running client time stays <= theta. */
export function waterfill(estimates, theta, order) {
  const sequence = ordered(estimates, order);
  let total = 0;
  let k = 0;
  for (const e of sequence) {
    if (total + e.c > theta) break;
    total += e.c;
    k += 1;
  }
  return prefixSplit(sequence, k, order);
}

/** The predicted client time of a client set (revi.control.split.set_time). */
export function setTime(estimates, clientIds, order, fixed = 0) {
  const client = new Set(clientIds);
  if (!client.size) return 0;
  const first = ordered(estimates, order)[0].id;
  return fixed + estimates.filter((e) => client.has(e.id)).reduce((s, e) => s + e.c - (e.id === first ? fixed : 0), 0);
}

export class Controller {
  constructor(mode, target) {
    this.order = MODE_ORDER[mode];
    if (!this.order) throw new Error(`mode must be one of ${Object.keys(MODE_ORDER)}, got ${mode}`);
    this.theta = Math.min(Math.max(target, THETA_MIN), THETA_MAX);
    this.thetaMax = this.theta; // the ceiling: theta never above the target
    this.measured = [];
    this.logFactor = 0;
  }

  get factor() {
    return Math.exp(this.logFactor);
  }

  /** The coming interval's split from a manifest's estimates, corrected by the factor. */
  decide(estimates) {
    const corrected = estimates.map((e) => ({ ...e, c: e.c * this.factor }));
    return waterfill(corrected, this.theta, this.order);
  }

  /** An interval's measured client time against the target; returns theta. `decided`:
   * whether the interval's split was decided at theta (a manifest of its own); one on
   * the last decision's split feeds the tracker and the adapter, and steps theta no
   * further (Controller.observe). */
  observe(measured, target, predictedC, measuredC, decided = true) {
    this.thetaMax = Math.max(target, THETA_MIN);
    let tracked = 0;
    if (measured !== 0) {
      this.measured.push(measured);
      if (this.measured.length > WINDOW) this.measured.shift();
      tracked = this.measured.reduce((s, v) => s + v, 0) / this.measured.length;
    }
    if (decided) this.theta = tracked < target ? this.theta + ALPHA : this.theta * BETA;
    this.theta = Math.min(Math.max(this.theta, THETA_MIN), this.thetaMax);
    if (predictedC > 0 && measuredC > 0) this.logFactor += ADAPT_RATE * (Math.log(measuredC / predictedC) - this.logFactor);
    return this.theta;
  }
}

/** A manifest's assets as the estimates a decision takes. */
export function estimatesOf(manifest) {
  return manifest.assets.map((a) => ({ id: a.id, distance: a.distance, c: a.c, b_vid: a.b_vid, b_enc: a.b_enc, background: a.kind === "background" }));
}
