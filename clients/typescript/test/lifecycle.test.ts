// The generated types, openapi-fetch and the stream helper against a real server: a job from
// creation to its final status, its metrics, a prediction, and errors as typed problems.
import assert from "node:assert/strict";
import { after, before, test } from "node:test";
import WebSocket from "ws";
import {
  type ConfigOverrides,
  createCpPpoClient,
  type MetricPoint,
  type Problem,
  type StreamMessage,
  stream,
  type WebSocketConstructor,
} from "../src/index.js";
import { type Server, startServer } from "./server.js";

// Compile-time checks that the helper takes the browser's WebSocket as well as the ws package's.
const browserWebSocket: WebSocketConstructor | undefined = globalThis.WebSocket;
const nodeWebSocket: WebSocketConstructor = WebSocket;
void browserWebSocket;

// A CartPole run of about a second: 8 updates of 256 steps, 4 evaluations.
const SHORT_JOB: ConfigOverrides = {
  env: "CartPole-v1",
  total_steps: 2048,
  n_steps: 256,
  n_epochs: 1,
  n_min: 50,
  n_update: 2,
  n_evaluations: 4,
  eval_episodes: 2,
};

async function collect(baseUrl: string, jobId: number, token?: string): Promise<StreamMessage[]> {
  const messages: StreamMessage[] = [];
  for await (const message of stream(baseUrl, jobId, { WebSocket: nodeWebSocket, token })) {
    messages.push(message);
  }
  return messages;
}

let server: Server;
before(async () => {
  server = await startServer();
});
after(() => server.stop());

test("a job streams to success and then predicts intervals", async () => {
  const client = createCpPpoClient({ baseUrl: server.baseUrl });
  const created = await client.POST("/jobs", { body: SHORT_JOB });
  assert.equal(created.response.status, 201);
  assert.ok(created.data);
  const job = created.data;
  assert.equal(job.config.total_steps, 2048);
  assert.equal(job.config.alpha, 0.1);

  const messages = await collect(server.baseUrl, job.id);
  const final = messages.at(-1);
  assert.ok(final?.type === "status");
  assert.equal(final.status, "succeeded");
  assert.equal(final.steps_done, 2048);
  assert.ok((final.result?.final_reward ?? 0) > 0);
  const points = messages.flatMap((m) => (m.type === "metric" ? [m] : []));
  assert.deepEqual(
    points.map((p) => p.step),
    Array.from({ length: 8 }, (_, i) => 256 * (i + 1)),
  );
  assert.equal(points.filter((p) => p.eval_reward_mean != null).length, 4);

  const history = await client.GET("/jobs/{id}/metrics", {
    params: { path: { id: job.id }, query: { since: 0 } },
  });
  const stored: MetricPoint[] = points.map(({ type, ...point }) => point);
  assert.deepEqual(history.data?.points, stored);

  const done = await client.GET("/jobs/{id}", { params: { path: { id: job.id } } });
  assert.equal(done.data?.status, "succeeded");
  assert.equal(done.data?.progress.fraction, 1);

  const answer = await client.POST("/predict", {
    body: { job_id: job.id, states: [[0, 0, 0, 0], [0.1, 0.5, -0.05, -0.5]] },
  });
  assert.ok(answer.data);
  assert.equal(answer.data.predictions.length, 2);
  // The job certified its final checkpoint before it succeeded: that is what answers.
  const calibration = answer.data.calibration;
  assert.equal(calibration.kind, "certified");
  assert.equal(calibration.calibration_id, done.data?.certification?.id);
  const q = calibration.q_hat;
  for (const p of answer.data.predictions) {
    assert.ok(p.lower != null && p.upper != null && p.sigma != null && q != null);
    assert.ok(p.lower <= p.value && p.value <= p.upper);
    assert.ok(Math.abs(p.upper - p.lower - 2 * q * p.sigma) < 1e-6 * (p.upper - p.lower));
    assert.ok(p.action === 0 || p.action === 1);
    assert.ok("probabilities" in p.distribution);
    const total = p.distribution.probabilities.reduce((a, b) => a + b, 0);
    assert.ok(Math.abs(total - 1) < 1e-6);
  }
});

test("an out-of-range alpha is a typed 422 problem", async () => {
  const client = createCpPpoClient({ baseUrl: server.baseUrl });
  const { data, error, response } = await client.POST("/jobs", {
    body: { env: "CartPole-v1", alpha: 1.5 },
  });
  assert.equal(response.status, 422);
  assert.equal(data, undefined);
  const problem: Problem | undefined = error;
  assert.equal(problem?.status, 422);
  assert.match(problem?.detail ?? "", /alpha/);
});

test("with a token the client and the stream authenticate", async () => {
  const guarded = await startServer("--api-token", "s3cret");
  try {
    const anonymous = await createCpPpoClient({ baseUrl: guarded.baseUrl }).GET("/envs");
    assert.equal(anonymous.response.status, 401);
    assert.equal(anonymous.error?.status, 401);
    await assert.rejects(collect(guarded.baseUrl, 1), /failed/);

    const client = createCpPpoClient({ baseUrl: guarded.baseUrl, token: "s3cret" });
    const envs = await client.GET("/envs");
    assert.ok(envs.data?.some((env) => env.id === "CartPole-v1"));
    const job = await client.POST("/jobs", { body: SHORT_JOB });
    assert.ok(job.data);
    const final = (await collect(guarded.baseUrl, job.data.id, "s3cret")).at(-1);
    assert.ok(final?.type === "status");
    assert.equal(final.status, "succeeded");
  } finally {
    await guarded.stop();
  }
});
