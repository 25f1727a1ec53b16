// The page's decision loop (src/revi/web/control.js) against the Python Controller on one
// trace (tests/web/test_web.py writes it into $REVI_VECTORS): the same split and theta in
// every interval.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { Controller, setTime } from "../../src/revi/web/control.js";

const folder = process.env.REVI_VECTORS;
const trace = folder ? JSON.parse(readFileSync(join(folder, "control.json"), "utf8")) : null;

test("the page decides every interval as the Python Controller did", { skip: !trace }, () => {
  const control = new Controller(trace.mode, trace.target);
  trace.intervals.forEach((want, i) => {
    const split = control.decide(want.estimates);
    assert.deepEqual(split.client, want.client, `interval ${i}`);
    const predicted = setTime(want.estimates, split.client, control.order, trace.fixed);
    const theta = control.observe(want.measured, trace.target, predicted, want.measured, want.decided);
    assert.ok(Math.abs(theta - want.theta) < 1e-9, `interval ${i}: theta ${theta} != ${want.theta}`);
  });
  const sizes = new Set(trace.intervals.map((t) => t.client.length));
  assert.ok(sizes.size >= 3, `the trace moves between splits: ${[...sizes]}`);
});
