// A quick sweep task for the tests (tests/it/sweep_local.rs, tests/it/sweep_slurm.rs).
// A ball dropped from `h + seed` mm on a plane for 2000 steps of 1e-5 s
// (free fall until it lands: z = h - g t^2 / 2), `delay` seconds of waiting first, a line
// appended to `counter` once its results are written, and a deliberate error when
// `seed == fail_seed`.
let h = if is_def_var("h") { h } else { 0.1 };
let seed = if is_def_var("seed") { seed } else { 1 };
let delay = if is_def_var("delay") { delay } else { 0.0 };
if is_def_var("fail_seed") && seed == fail_seed { throw `deliberate failure of seed ${seed}`; }
let t0 = timestamp();
while t0.elapsed < delay { }
let z0 = h + 0.001 * seed.to_float();
command("model new");
command("contact model linear kn 1e5 friction 0.3 damp-normal 0.5 damp-shear 0.5");
command("wall create plane name floor position (0,0,0) normal (0,0,1)");
command(`ball create position (0,0,${z0}) radius 0.01`);
command("ball attribute density 2650");
command("model timestep fix 1e-5");
command("model gravity 0 0 -9.81");
command("model cycle 2000");
let b = ball(0);
let verdict = if b.pos.z > 0.5 * z0 { "high" } else { "low" };
write_text(`${out}/results.json`, #{ z: b.pos.z, vz: b.vel.z, z0: z0, steps: 2000, verdict: verdict }.to_json());
if is_def_var("counter") { append_text(counter, `${out}` + "\n"); }
