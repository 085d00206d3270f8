// The dashboard in a real browser (Debian's Chromium) against a real server: a job launched
// from the form draws its charts live, a late viewer gets the whole history, ?token= is
// honoured, and an env registered from an env server (the Python one, from the venv
// $CP_PPO_PY_VENV) is offered and trains. Leaves screenshots in target/artifacts/ (or
// $CP_PPO_ARTIFACTS).
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { after, before, test } from "node:test";
import { type BrowserContext, chromium, type Page } from "playwright-core";
import { type Server, startServer } from "../../clients/typescript/test/server.js";
import { startDashboardProxy } from "./proxy.js";

const repo = resolve(import.meta.dirname, "../..");
const artifacts = process.env.CP_PPO_ARTIFACTS ?? join(repo, "target/artifacts");
const venv = process.env.CP_PPO_PY_VENV ?? "/var/tmp/cp-ppo-venv";

// 32 updates of 256 steps (4 epochs each), 8 evaluations: long enough to watch the curves grow
// even on a fast machine.
const JOB_FIELDS = { n_steps: 256, n_epochs: 4, n_min: 50, n_update: 2, n_evaluations: 8, eval_episodes: 2 };
const TOTAL_STEPS = 8192;

interface Dashboard {
  origin: string;
  stop(): Promise<void>;
}

/**
 * The server's own GET / when it serves the repo's dashboard/index.html, else that page through
 * a proxy: the binary embeds the page when it is built, so one built before the page last
 * changed serves an older one.
 */
async function dashboardFor(server: Server): Promise<Dashboard> {
  const page = join(repo, "dashboard/index.html");
  const home = await fetch(`${server.baseUrl}/`);
  const html = (home.headers.get("content-type") ?? "").startsWith("text/html") ? await home.text() : null;
  if (home.ok && html === readFileSync(page, "utf8")) {
    console.log(`the server serves the dashboard at ${server.baseUrl}/`);
    return { origin: server.baseUrl, stop: async () => {} };
  }
  console.log(
    html === null
      ? "this binary has no GET /: serving dashboard/index.html through a proxy"
      : "this binary serves another dashboard/index.html (built before the page changed): serving the repo's through a proxy",
  );
  return startDashboardProxy(Number(new URL(server.baseUrl).port), page);
}

interface EnvServer {
  address: string;
  stop(): Promise<void>;
}

/** `python -m cp_ppo_client.env_server --env <env> --port 0`, at the address it prints. */
async function startEnvServer(env: string): Promise<EnvServer> {
  const child = spawn(join(venv, "bin/python"), ["-m", "cp_ppo_client.env_server", "--env", env, "--port", "0"], {
    cwd: join(repo, "clients/python"),
    stdio: ["ignore", "pipe", "pipe"],
  });
  const exited = new Promise<void>((done) => child.once("exit", () => done()));
  let output = "";
  // Read both pipes to the end, so the server never blocks on a full one; keep the tail.
  const keep = (chunk: Buffer) => (output = (output + chunk.toString()).slice(-8000));
  child.stderr.on("data", keep);
  const address = await new Promise<string>((started, failed) => {
    const timer = setTimeout(() => {
      child.kill("SIGKILL");
      failed(new Error(`env_server did not start within 60 s: ${output}`));
    }, 60_000);
    child.stdout.on("data", (chunk: Buffer) => {
      keep(chunk);
      const line = /^env_server: serving \S+ on (\S+:\d+)$/m.exec(output);
      if (line) {
        clearTimeout(timer);
        started(line[1]!);
      }
    });
    child.once("error", (e) => failed(e));
    child.once("exit", (code) => {
      clearTimeout(timer);
      failed(new Error(`env_server exited with ${code} before it served: ${output}`));
    });
  });
  return {
    address,
    stop: async () => {
      if (child.exitCode === null && child.signalCode === null) child.kill("SIGTERM");
      const killer = setTimeout(() => child.kill("SIGKILL"), 10_000);
      await exited;
      clearTimeout(killer);
    },
  };
}

let profile: string;
let browser: BrowserContext;
const running: { stop(): Promise<void> }[] = [];

before(async () => {
  profile = mkdtempSync(join(tmpdir(), "cp-ppo-chromium-"));
  browser = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1440, height: 960 },
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
    ],
  });
});

after(async () => {
  await browser?.close();
  for (const service of running.reverse()) await service.stop();
  rmSync(profile, { recursive: true, force: true });
});

async function open(url: string): Promise<{ page: Page; errors: string[] }> {
  const page = await browser.newPage();
  const errors: string[] = [];
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  await page.goto(url);
  await page.waitForSelector("select[name=env] option[value='CartPole-v1']", { state: "attached" });
  return { page, errors };
}

async function launchFromForm(page: Page, env = "CartPole-v1", fields: object = JOB_FIELDS): Promise<void> {
  await page.selectOption("select[name=env]", env);
  await page.selectOption("select[name=algorithm]", "cp-ppo");
  await page.fill("input[name=seed]", "3");
  await page.fill("input[name=alpha]", "0.1");
  await page.fill("input[name=total_steps]", String(TOTAL_STEPS));
  await page.click("details summary");
  await page.fill("textarea[name=extra]", JSON.stringify(fields));
  await page.click("form#launch button[type=submit]");
}

/** data-points of every drawn series and band, by name. */
function drawnPoints(page: Page): Promise<Record<string, number>> {
  return page.evaluate(() =>
    Object.fromEntries(
      [...document.querySelectorAll("svg.chart [data-points]")].map((node) => [
        node.getAttribute("data-series") ?? `band:${node.closest("svg")?.dataset.chart}`,
        Number(node.getAttribute("data-points")),
      ]),
    ),
  );
}

const FIELDS = [
  "eval_reward_mean",
  "q_hat",
  "coverage_online",
  "coverage_online_median",
  "coverage_window",
  "coverage_eval",
  "interval_width",
  "interval_width_median",
];

test("a job launched from the form draws live charts, and a late viewer sees its whole history", async () => {
  const server = await startServer();
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const { page, errors } = await open(`${dashboard.origin}/`);

  // Every redraw of the q-hat chart, recorded in the page, to see the curve grow while it trains.
  await page.evaluate(() => {
    const seen: number[] = ((window as unknown as { qHatCounts: number[] }).qHatCounts = []);
    const chart = document.getElementById("chart-qhat")!;
    new MutationObserver(() => {
      const path = chart.querySelector("path[data-series=q_hat]");
      if (path) seen.push(Number(path.getAttribute("data-points")));
    }).observe(chart, { childList: true });
  });
  await launchFromForm(page);
  await page.waitForSelector("#job-status.succeeded", { timeout: 60_000 });
  const jobId = Number(await page.locator("tbody tr.selected").getAttribute("data-job"));

  const history = (await (await fetch(`${server.baseUrl}/jobs/${jobId}/metrics?since=0`)).json()) as {
    points: Record<string, number | null>[];
  };
  assert.equal(history.points.length, TOTAL_STEPS / JOB_FIELDS.n_steps);
  const expected = Object.fromEntries(FIELDS.map((f) => [f, history.points.filter((p) => p[f] != null).length]));
  assert.equal(expected.eval_reward_mean, JOB_FIELDS.n_evaluations);
  assert.ok(expected.coverage_online! > 0 && expected.coverage_eval! > 0);

  await page.waitForFunction(
    (n) => Number(document.querySelector("path[data-series=q_hat]")?.getAttribute("data-points")) === n,
    expected.q_hat,
  );
  const drawn = await drawnPoints(page);
  for (const field of FIELDS) assert.equal(drawn[field], expected[field], field);
  assert.equal(drawn["band:reward"], expected.eval_reward_mean, "the ± std band has a point per evaluation");
  assert.equal(drawn["band:coverage"], expected.coverage_online_median, "the IQR band follows the median");
  assert.ok(expected.coverage_online_median! > 0, "the job has calibrated rollouts");
  assert.match(await page.locator("#job-head").innerText(), /per rollout [\d.]+ \[[\d.]+, [\d.]+\]/);
  assert.equal(await page.locator("[data-chart=coverage] [data-ref='target 0.9']").count(), 1);
  assert.match(await page.locator(`tbody tr[data-job='${jobId}']`).innerText(), /succeeded/);
  // The job certified its final checkpoint before it succeeded: the head says what was found
  // (CartPole's preset certifies with 250 test episodes).
  await page.waitForFunction(() => /test coverage/.test(document.getElementById("certification")?.textContent ?? ""));
  assert.match(await page.locator("#certification").innerText(), /q̂ \S+ at α 0\.1 · test coverage [\d.]+ \[[\d.]+, [\d.]+\] over 250 episodes/);
  // Its coverage by bin: of sigma, of the step and of each of CartPole's four features, every
  // one of the 250 test states in one bin of each.
  const binnings = await page.evaluate(() =>
    [...document.querySelectorAll<HTMLElement>("#conditional-table tr")].map((row) => [
      row.dataset.binning,
      [...row.querySelectorAll<HTMLElement>("td")].reduce((n, cell) => n + Number(cell.dataset.n), 0),
    ]),
  );
  assert.deepEqual(binnings, [["σ(s)", 250], ["step", 250], ["feature 0", 250], ["feature 1", 250], ["feature 2", 250], ["feature 3", 250]]);
  assert.equal(await page.locator("#conditional-table td.worst").count(), 1);

  const counts = await page.evaluate(() => (window as unknown as { qHatCounts: number[] }).qHatCounts);
  const distinct = [...new Set(counts)];
  assert.ok(distinct.length >= 3, `the curve grew while training: redraws saw ${distinct.join(", ")} points`);
  assert.deepEqual(counts, [...counts].sort((a, b) => a - b), "points are never lost");

  // The job's charts: q-hat and the widths on a log axis, the others linear.
  const scales = await page.evaluate(() =>
    Object.fromEntries([...document.querySelectorAll<SVGElement>("#detail svg.chart")].map((svg) => [svg.dataset.chart, svg.dataset.scale])),
  );
  assert.deepEqual(scales, { reward: "linear", q_hat: "log", coverage: "linear", interval_width: "log" });
  assert.equal(await page.locator("#chart-qhat text", { hasText: "log scale" }).count(), 1);

  mkdirSync(artifacts, { recursive: true });
  await page.screenshot({ path: join(artifacts, "dashboard.png"), fullPage: true });
  await page.locator("figure", { has: page.locator("#chart-qhat") }).screenshot({ path: join(artifacts, "qhat-log.png") });

  // A viewer who opens the finished job gets the whole curve from the stream's history.
  const late = await open(`${dashboard.origin}/#job=${jobId}`);
  await late.page.waitForSelector("#job-status.succeeded");
  await late.page.waitForFunction(
    (n) => Number(document.querySelector("path[data-series=q_hat]")?.getAttribute("data-points")) === n,
    expected.q_hat,
  );
  assert.deepEqual(await drawnPoints(late.page), drawn);
  await late.page.waitForFunction(() => /test coverage/.test(document.getElementById("certification")?.textContent ?? ""));
  assert.deepEqual([...errors, ...late.errors], []);
});

test("a refused job shows the service's problem detail in the form", async () => {
  const server = await startServer();
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const { page } = await open(`${dashboard.origin}/`);
  await page.fill("input[name=alpha]", "1.5");
  await page.click("form#launch button[type=submit]");
  await page.waitForFunction(() => document.getElementById("form-error")?.textContent !== "");
  assert.match(await page.locator("#form-error").innerText(), /alpha: 1\.5 is outside the allowed range/);
  assert.equal(await page.locator("tbody tr").count(), 0);
});

test("opened with ?token=, the page sends the token on its requests and its stream", async () => {
  const server = await startServer("--api-token", "s3cret");
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const { page, errors } = await open(`${dashboard.origin}/?token=s3cret`);
  await launchFromForm(page);
  await page.waitForSelector("#job-status.succeeded", { timeout: 60_000 });
  await page.waitForFunction(() => Number(document.querySelector("path[data-series=q_hat]")?.getAttribute("data-points")) > 0);
  assert.deepEqual(errors, []);
});

test("an env registered from an env server is offered in its own group, and a job trains on it", async () => {
  const server = await startServer();
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const envServer = await startEnvServer("CartPole-v1");
  running.push(envServer);

  // Opened before any env is registered: only built-in envs, and a hint on how to add one.
  const { page, errors } = await open(`${dashboard.origin}/`);
  const groups = () =>
    page.evaluate(() => [...document.querySelectorAll("select[name=env] optgroup")].map((g) => g.getAttribute("label")));
  assert.deepEqual(await groups(), ["Built-in"]);
  assert.match(await page.locator("#env-note").innerText(), /POST \/envs curl -d '\{"name": .*"address": .*' http:\/\/\S+\/envs$/);
  mkdirSync(artifacts, { recursive: true });
  await page.locator("section", { has: page.locator("form#launch") }).screenshot({ path: join(artifacts, "env-hint.png") });
  await page.selectOption("select[name=env]", "Acrobot-v1");

  const registered = await fetch(`${server.baseUrl}/envs`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify({ name: "dash-cartpole", address: envServer.address }),
  });
  assert.equal(registered.status, 201, await registered.text());

  // The select refreshes when it gains focus, and keeps what was selected.
  await page.focus("select[name=env]");
  const option = page.locator("select[name=env] optgroup[label='Your envs (env servers)'] option[value='dash-cartpole']");
  await option.waitFor({ state: "attached" });
  assert.equal(await option.innerText(), `dash-cartpole — CartPole-v1 at ${envServer.address}`);
  assert.deepEqual(await groups(), ["Built-in", "Your envs (env servers)"]);
  assert.equal(await page.locator("select[name=env]").inputValue(), "Acrobot-v1");
  assert.ok(await page.locator("#env-note").isHidden(), "no note under a built-in env once one is registered");

  await page.selectOption("select[name=env]", "dash-cartpole");
  assert.equal(
    await page.locator("#env-note").innerText(),
    "Box(4) observations, Discrete(2) actions, time limit 500; a resumed job starts fresh episodes",
  );
  // The remote preset (Stable-Baselines3's) fills the placeholders.
  assert.equal(await page.locator("input[name=lambda]").getAttribute("placeholder"), "0.1");

  await launchFromForm(page, "dash-cartpole", { ...JOB_FIELDS, certify_episodes: 20, certify_test_episodes: 10 });
  await page.waitForSelector("#job-status.succeeded", { timeout: 60_000 });
  const jobId = Number(await page.locator("tbody tr.selected").getAttribute("data-job"));
  const job = (await (await fetch(`${server.baseUrl}/jobs/${jobId}`)).json()) as { env: string; episode_resume: string };
  assert.deepEqual([job.env, job.episode_resume], ["dash-cartpole", "fresh"]);

  const history = (await (await fetch(`${server.baseUrl}/jobs/${jobId}/metrics?since=0`)).json()) as {
    points: Record<string, number | null>[];
  };
  const qHats = history.points.filter((p) => p.q_hat != null).length;
  assert.ok(qHats > 0, "the job has calibrated rollouts");
  await page.waitForFunction(
    (n) => Number(document.querySelector("path[data-series=q_hat]")?.getAttribute("data-points")) === n,
    qHats,
  );
  assert.ok((await drawnPoints(page)).eval_reward_mean! > 0, "the reward chart has evaluations");
  assert.match(await page.locator("#job-head .title").innerText(), /dash-cartpole/);
  assert.equal(await page.locator("#env-kind").innerText(), `env remote: CartPole-v1 at ${envServer.address}`);
  await page.waitForFunction(() => /test coverage/.test(document.getElementById("certification")?.textContent ?? ""));
  assert.match(await page.locator("#certification").innerText(), /over 10 episodes/);

  await page.screenshot({ path: join(artifacts, "remote-env.png"), fullPage: true });
  assert.deepEqual(errors, []);
  await envServer.stop();
});

test("a sweep's page draws each config's mean and band over seeds, its summary, and a paired comparison", async () => {
  const server = await startServer();
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const seeds = [0, 1, 2];
  const created = await fetch(`${server.baseUrl}/sweeps`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify({
      name: "ppo vs cp-ppo",
      base: { env: "CartPole-v1", total_steps: 4096, ...JOB_FIELDS, certify_episodes: 40, certify_test_episodes: 20 },
      parameters: { algorithm: { values: ["ppo", "cp-ppo"] } },
      seeds,
    }),
  });
  assert.equal(created.status, 201);
  const sweep = (await created.json()) as { id: number };
  const { page, errors } = await open(`${dashboard.origin}/#sweep=${sweep.id}`);
  await page.waitForSelector(`#sweeps tr[data-sweep="${sweep.id}"]`);
  // Each config's curve is the mean of its seeds at every evaluation, with a band of as many points.
  await page.waitForFunction(
    (n) => [0, 1].every((c) => Number(document.querySelector(`path[data-series="config ${c}"]`)?.getAttribute("data-points")) === n)
      && document.querySelectorAll("#sweep-summary tbody tr").length === 2
      && [...document.querySelectorAll("#sweep-summary tbody tr")].every((row) => row.children[2]?.textContent === "3"),
    JOB_FIELDS.n_evaluations,
    { timeout: 120_000 },
  );
  const bands = await page.evaluate(() =>
    [...document.querySelectorAll("#chart-sweep polygon[data-band]")].map((b) => Number(b.getAttribute("data-points"))));
  assert.deepEqual(bands, [JOB_FIELDS.n_evaluations, JOB_FIELDS.n_evaluations]);
  const iqm = await page.locator("#sweep-summary tbody tr").first().locator("td").nth(5).innerText();
  assert.match(iqm, /^-?[\d.]+ \[-?[\d.]+, -?[\d.]+\]$/);
  await page.click("#compare-run");
  await page.waitForFunction(() => /probability of improvement/.test(document.getElementById("compare-result")?.textContent ?? ""));
  const compared = await page.locator("#compare-result").innerText();
  assert.match(compared, /config 1 − config 0 over 3 seeds: -?[\d.]+ \[-?[\d.]+, -?[\d.]+\], paired t = /);
  mkdirSync(artifacts, { recursive: true });
  await page.screenshot({ path: join(artifacts, "sweep.png"), fullPage: true });

  // With successive halving at half the steps: one configuration goes on, the other stops,
  // and the summary's last column says so with each one's score at the rung.
  const halving = await fetch(`${server.baseUrl}/sweeps`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify({
      name: "halving",
      base: { env: "CartPole-v1", total_steps: 4096, ...JOB_FIELDS, certify_episodes: 0 },
      parameters: { learning_rate: { values: [1e-4, 3e-3] } },
      seeds: [0, 1],
      early_stopping: { rungs: [0.5] },
    }),
  });
  assert.equal(halving.status, 201);
  const halved = (await halving.json()) as { id: number };
  const later = await open(`${dashboard.origin}/#sweep=${halved.id}`);
  await later.page.waitForFunction(() => {
    const cells = [...document.querySelectorAll("#sweep-summary tbody tr")].map((row) => row.lastElementChild?.textContent ?? "");
    return cells.length === 2 && cells.filter((c) => /^stopped at 50%/.test(c)).length === 1
      && cells.filter((c) => /^kept \(50%: -?[\d.]+\)$/.test(c)).length === 1;
  }, undefined, { timeout: 120_000 });
  assert.equal(await later.page.locator("#sweep-summary td.stopped").count(), 1);
  assert.deepEqual([...errors, ...later.errors], []);
});

test("a model's page shows its versions, aliases and monitoring, and the alarm once feedback drifts", async () => {
  const server = await startServer();
  running.push(server);
  const dashboard = await dashboardFor(server);
  running.push(dashboard);
  const post = async (path: string, body: object) => {
    const response = await fetch(`${server.baseUrl}${path}`, {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify(body),
    });
    const text = await response.text();
    assert.ok(response.ok, `${path}: ${response.status} ${text}`);
    return JSON.parse(text);
  };
  const job = await post("/jobs", { env: "CartPole-v1", total_steps: 2048, ...JOB_FIELDS, certify_episodes: 100, certify_test_episodes: 50 });
  for (let status = ""; status !== "succeeded";) {
    await new Promise((resolve) => setTimeout(resolve, 200));
    status = (await (await fetch(`${server.baseUrl}/jobs/${job.id}`)).json()).status;
  }
  await post("/models", { name: "cartpole", description: "balances a pole" });
  await post("/models/cartpole/versions", { job_id: job.id });
  // A second name for the same checkpoint, never opened: it is served by the same calibration.
  await post("/models", { name: "twin" });
  await post("/models/twin/versions", { job_id: job.id });
  await fetch(`${server.baseUrl}/models/cartpole/aliases/champion`, {
    method: "PUT",
    headers: { "content-type": "application/json" },
    body: JSON.stringify({ version: 1 }),
  });
  const { page, errors } = await open(`${dashboard.origin}/#model=cartpole`);
  await page.waitForSelector(`#models tr[data-model="cartpole"]`);
  await page.waitForFunction(() => /no feedback/.test(document.getElementById("model-versions")?.textContent ?? ""));
  assert.match(await page.locator("#model-head").innerText(), /champion → 1/);
  // Returns far from every interval: the scores are beyond the certification's, and the
  // martingale crosses its alarm level within a few dozen.
  const states = Array.from({ length: 40 }, (_, i) => [0.01 * i, 0, 0.001 * i, 0]);
  const answer = await post("/predict", { model: "cartpole@champion", states });
  const feedback = answer.predictions.map((p: { prediction_id: string; value: number }) =>
    ({ prediction_id: p.prediction_id, realized_return: p.value + 1000 }));
  const taken = await post("/predictions/feedback", { feedback });
  assert.equal(taken.monitors[0].alarm, true);
  await page.waitForFunction(() => document.querySelector("#model-versions .badge.alarm") !== null, undefined, { timeout: 10_000 });
  const row = await page.locator("#model-versions tbody tr").first().innerText();
  assert.match(row, /sampled/);
  assert.match(row, /0 \[0, 0\.0\d+\] at α = 0\.1/);
  await page.waitForSelector(`#models tr.alarmed[data-model="cartpole"]`);
  // The list marks a model that was never opened from the list alone.
  await page.waitForSelector(`#models tr.alarmed[data-model="twin"]`, { timeout: 10_000 });
  mkdirSync(artifacts, { recursive: true });
  await page.screenshot({ path: join(artifacts, "model.png"), fullPage: true });
  assert.deepEqual(errors, []);
});
