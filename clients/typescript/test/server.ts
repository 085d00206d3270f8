// A real `cp-ppo serve` on a free port with a fresh SQLite file in a temp folder.
import { type ChildProcess, spawn } from "node:child_process";
import { closeSync, mkdtempSync, openSync, readFileSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const repo = resolve(import.meta.dirname, "../../..");
export const binary = process.env.CP_PPO_BIN ?? join(repo, "target/release/cp-ppo");

async function freePort(): Promise<number> {
  const server = createServer();
  await new Promise<void>((done) => server.listen(0, "127.0.0.1", done));
  const address = server.address();
  await new Promise((done) => server.close(done));
  if (address === null || typeof address === "string") throw new Error("no port");
  return address.port;
}

export interface Server {
  baseUrl: string;
  stop(): Promise<void>;
}

export async function startServer(...args: string[]): Promise<Server> {
  const folder = mkdtempSync(join(tmpdir(), "cp-ppo-ts-"));
  const addr = `127.0.0.1:${await freePort()}`;
  const logPath = join(folder, "server.log");
  const log = openSync(logPath, "w");
  const child: ChildProcess = spawn(
    binary,
    ["serve", "--addr", addr, "--database", `sqlite://${join(folder, "cp-ppo.db")}`, "--workers", "1", ...args],
    {
      stdio: ["ignore", log, log],
      // The flags alone configure it: no CP_PPO_API_TOKEN and the like from outside.
      env: Object.fromEntries(Object.entries(process.env).filter(([k]) => !k.startsWith("CP_PPO_"))),
    },
  );
  // The child has its own descriptor of the log.
  closeSync(log);
  const exited = new Promise<void>((done) => child.once("exit", () => done()));
  const baseUrl = `http://${addr}`;
  const deadline = Date.now() + 30_000;
  while (Date.now() < deadline) {
    if (child.exitCode !== null) throw new Error(`cp-ppo serve exited: ${readFileSync(logPath, "utf8")}`);
    try {
      if ((await fetch(`${baseUrl}/health`)).ok) {
        return {
          baseUrl,
          stop: async () => {
            child.kill("SIGTERM");
            await exited;
            rmSync(folder, { recursive: true, force: true });
          },
        };
      }
    } catch {
      await new Promise((wait) => setTimeout(wait, 50));
    }
  }
  child.kill("SIGKILL");
  throw new Error(`cp-ppo serve did not answer /health at ${baseUrl}`);
}
