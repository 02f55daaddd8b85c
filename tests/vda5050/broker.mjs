// Test fixture for the node tests: Debian's mosquitto on a free 127.0.0.1 port with a config
// generated in a temporary directory (no system service, no persistence), the same config as
// the C++ fixture (tests/server/vda5050/mosquitto_broker.hpp, docs/vda5050.md "The broker in the
// tests"). stop() kills it (clients see a broken connection); start() brings it back on the port.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

export const MOSQUITTO = '/usr/sbin/mosquitto';

async function freePort() {
  return new Promise((resolve, reject) => {
    const srv = net.createServer();
    srv.on('error', reject);
    srv.listen(0, '127.0.0.1', () => {
      const { port } = srv.address();
      srv.close(() => resolve(port));
    });
  });
}

async function accepts(port) {
  return new Promise((resolve) => {
    const s = net.connect(port, '127.0.0.1');
    s.on('connect', () => { s.destroy(); resolve(true); });
    s.on('error', () => resolve(false));
  });
}

export async function startBroker() {
  if (!fs.existsSync(MOSQUITTO)) throw new Error(`${MOSQUITTO} is missing: install Debian's mosquitto (.ci/deps)`);
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'agv-mosquitto-'));
  const port = await freePort();
  const conf = path.join(dir, 'mosquitto.conf');
  const lines = [`listener ${port} 127.0.0.1`, 'persistence false', `log_dest file ${dir}/mosquitto.log`,
    'log_type error', 'log_type warning', 'log_type notice', 'allow_anonymous true'];
  // As root, mosquitto drops to the user `mosquitto`, who cannot read this private directory.
  if (process.getuid && process.getuid() === 0) lines.push('user root');
  fs.writeFileSync(conf, lines.join('\n') + '\n');
  let child = null;
  const broker = {
    port,
    url: `mqtt://127.0.0.1:${port}`,
    async start() {
      child = spawn(MOSQUITTO, ['-c', conf], { stdio: 'ignore' });
      const deadline = Date.now() + 5000;
      while (!(await accepts(port))) {
        if (Date.now() > deadline) throw new Error(`mosquitto did not listen on ${port}`);
        await new Promise((r) => setTimeout(r, 20));
      }
    },
    async stop() {
      if (!child) return;
      const c = child;
      child = null;
      await new Promise((r) => { c.once('exit', r); c.kill('SIGKILL'); });
    },
    async close() {
      await broker.stop();
      fs.rmSync(dir, { recursive: true, force: true });
    },
  };
  await broker.start();
  return broker;
}
