// The dashboard in a real browser (Debian's Chromium) against a real server: a job launched
// from the form draws its charts live, a late viewer gets the whole history, and ?token= is
// honoured. Leaves a screenshot in target/artifacts/ (or $CP_PPO_ARTIFACTS).
import assert from "node:assert/strict";
import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { after, before, test } from "node:test";
import { type BrowserContext, chromium, type Page } from "playwright-core";
import { type Server, startServer } from "../../clients/typescript/test/server.js";
import { startDashboardProxy } from "./proxy.js";

const repo = resolve(import.meta.dirname, "../..");
const artifacts = process.env.CP_PPO_ARTIFACTS ?? join(repo, "target/artifacts");

// 32 updates of 256 steps (4 epochs each), 8 evaluations: long enough to watch the curves grow
// even on a fast machine.
const JOB_FIELDS = { n_steps: 256, n_epochs: 4, n_min: 50, n_update: 2, n_evaluations: 8, eval_episodes: 2 };
const TOTAL_STEPS = 8192;

interface Dashboard {
  origin: string;
  stop(): Promise<void>;
}

/** The server's own GET / when it has one, else the repo's page through a proxy. */
async function dashboardFor(server: Server): Promise<Dashboard> {
  const home = await fetch(`${server.baseUrl}/`);
  if (home.ok && (home.headers.get("content-type") ?? "").startsWith("text/html")) {
    console.log(`the server serves the dashboard at ${server.baseUrl}/`);
    return { origin: server.baseUrl, stop: async () => {} };
  }
  console.log("this binary has no GET /: serving dashboard/index.html through a proxy");
  return startDashboardProxy(Number(new URL(server.baseUrl).port), join(repo, "dashboard/index.html"));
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

async function launchFromForm(page: Page): Promise<void> {
  await page.selectOption("select[name=env]", "CartPole-v1");
  await page.selectOption("select[name=algorithm]", "cp-ppo");
  await page.fill("input[name=seed]", "3");
  await page.fill("input[name=alpha]", "0.1");
  await page.fill("input[name=total_steps]", String(TOTAL_STEPS));
  await page.click("details summary");
  await page.fill("textarea[name=extra]", JSON.stringify(JOB_FIELDS));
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
  // The job certified its final checkpoint before it succeeded: the head says what was found.
  await page.waitForFunction(() => /test coverage/.test(document.getElementById("certification")?.textContent ?? ""));
  assert.match(await page.locator("#certification").innerText(), /q̂ \S+ at α 0\.1 · test coverage [\d.]+ \[[\d.]+, [\d.]+\] over 500 episodes/);

  const counts = await page.evaluate(() => (window as unknown as { qHatCounts: number[] }).qHatCounts);
  const distinct = [...new Set(counts)];
  assert.ok(distinct.length >= 3, `the curve grew while training: redraws saw ${distinct.join(", ")} points`);
  assert.deepEqual(counts, [...counts].sort((a, b) => a - b), "points are never lost");

  mkdirSync(artifacts, { recursive: true });
  await page.screenshot({ path: join(artifacts, "dashboard.png"), fullPage: true });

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
