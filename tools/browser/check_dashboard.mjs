// Checks the live monitor's dashboard in Debian's headless Chromium (through playwright-core):
// writes a 16 s drive (the driver looks away from 5 s to 12 s: distraction at 8 s), starts
//   heed monitor DRIVE --events F --realtime --serve 127.0.0.1:0 --serve-wait-s 30
// (a free loopback port, printed by heed), opens the page and checks that it loads, updates at
// >= 10 Hz during the replay, shows the warning banner when the distraction comes, logs the event,
// draws both figures, requests nothing but its own server and logs no console error.
//   node tools/browser/check_dashboard.mjs --heed build/release/heed [--screenshot OUT.png]
// Prints "N passed, M failed"; exits non-zero on any failure; bounded to 90 s.
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
const heedBin = path.resolve(opt('--heed', 'build/release/heed'));
const shot = opt('--screenshot', '');
const exe = process.env.CHROMIUM || '/usr/bin/chromium';

let passed = 0, failed = 0;
const check = (ok, what) => {
  if (ok) { passed++; } else { failed++; console.log(`FAIL ${what}`); }
};
const finish = code => {
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(code !== undefined ? code : (failed > 0 ? 1 : 0));
};
for (const [file, what] of [[exe, 'Chromium'], [heedBin, 'the heed binary']]) {
  if (!fs.existsSync(file)) {
    console.log(`check_dashboard: ${what} not found at ${file}`);
    failed++;
    finish(1);
  }
}

// The drive: head at 30 Hz, a pedestrian and a parked car at 10 Hz, a standing ego.
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'heed_dashboard_'));
const drive = path.join(dir, 'drive');
fs.mkdirSync(drive);
const t0 = 1700000000;
let head = 't,yaw_deg,pitch_deg,confidence\n';
for (let k = 0; k < 16 * 30; k++) {
  const t = k / 30;
  const yaw = t >= 5 && t < 12 ? -50 : 0;
  head += `${(t0 + t).toFixed(4)},${yaw.toFixed(2)},-5.00,0.95\n`;
}
let objects = 't,class,id,x_m,y_m,width_m,length_m\n', ego = 't,x_m,y_m,heading_rad,speed_mps\n';
for (let k = 0; k < 160; k++) {
  const t = (t0 + k / 10).toFixed(4);
  // A parked car in the ROI and a pedestrian walking on the kerb outside it (|y| > 10 m).
  objects += `${t},car,1,12.0,5.5,1.8,4.5\n` +
             `${t},pedestrian,2,${(14 - k * 0.03).toFixed(2)},-12.0,0.5,0.5\n`;
  ego += `${t},0,0,0,0\n`;
}
fs.writeFileSync(path.join(drive, 'head.csv'), head);
fs.writeFileSync(path.join(drive, 'objects.csv'), objects);
fs.writeFileSync(path.join(drive, 'ego.csv'), ego);
const events = path.join(dir, 'events.csv');

const child = spawn(heedBin, ['monitor', drive, '--events', events, '--realtime', '-q',
                              '--serve', '127.0.0.1:0', '--serve-wait-s', '30'],
                    { stdio: ['ignore', 'ignore', 'pipe'] });
let stderr = '';
const url = await new Promise(resolve => {
  const timer = setTimeout(() => resolve(null), 15000);
  child.stderr.on('data', d => {
    stderr += d;
    const m = /dashboard at (http:\/\/127\.0\.0\.1:\d+\/)/.exec(stderr);
    if (m) { clearTimeout(timer); resolve(m[1]); }
  });
  child.on('exit', () => { clearTimeout(timer); resolve(null); });
});
const deadline = setTimeout(() => {
  console.log('FAIL check_dashboard took longer than 90 s');
  child.kill('SIGKILL');
  failed++;
  finish(1);
}, 90000);
check(url !== null, `heed printed no dashboard URL on 127.0.0.1: ${stderr.trim()}`);
if (url === null) { child.kill('SIGKILL'); finish(1); }

const browser = await chromium.launch({
  executablePath: exe,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [], foreign = [];
  page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', e => errors.push(String(e)));
  page.on('request', r => { if (!r.url().startsWith(url)) foreign.push(r.url()); });
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__heed && window.__heed.updates > 0, null,
                             { timeout: 15000 })
      .catch(e => { throw new Error(`no update in 15 s (${errors.join(' | ')}): ${e}`); });
  // Update rate during the replay: state messages over 2 s.
  const n0 = await page.evaluate(() => window.__heed.updates);
  await page.waitForTimeout(2000);
  const n1 = await page.evaluate(() => window.__heed.updates);
  const rate = (n1 - n0) / 2;
  check(rate >= 10, `the page updated at ${rate} Hz, expected >= 10 Hz`);
  const before = await page.$eval('#banner', b => b.dataset.level);
  check(before === 'info', `banner level before the distraction is ${before}`);
  // The distraction comes at 8 s of data.
  let level = null;
  try {
    await page.waitForFunction(
        () => ['low', 'high'].includes(document.getElementById('banner').dataset.level), null,
        { timeout: 20000 });
    level = await page.$eval('#banner', b => b.dataset.level + ': ' + b.textContent);
  } catch (e) { /* checked below */ }
  check(level !== null && /distraction/.test(level),
        `no warning banner for the distraction (${level})`);
  const logged = await page.$$eval('#log div[data-kind=distraction]', d => d.length);
  check(logged === 1, `event log has ${logged} distraction rows, expected 1`);
  const st = await page.evaluate(() => window.__heed.last);
  check(st && st.users.length === 2, `the top-down view has ${st && st.users.length} road users`);
  // Both canvases have drawn pixels.
  const drawn = await page.evaluate(() => ['top', 'trace'].map(id => {
    const c = document.getElementById(id);
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++;
    return n;
  }));
  check(drawn[0] > 1000 && drawn[1] > 200, `figures not drawn: ${drawn}`);
  if (shot) await page.screenshot({ path: shot });
  check(errors.length === 0, `console errors: ${errors.join(' | ')}`);
  check(foreign.length === 0, `requests to other servers: ${foreign.join(' ')}`);
  console.log(`dashboard ${url}: ${rate} updates/s, banner "${level}"`);
} catch (e) {
  check(false, `${e}`);
  child.kill('SIGKILL');
  await browser.close();
  fs.rmSync(dir, { recursive: true, force: true });
  finish(1);
} finally {
  await browser.close();
}
// The replay ends at 16 s of data (events.csv is in place); then heed serves until SIGTERM.
const done = await new Promise(resolve => {
  const timer = setTimeout(() => resolve(false), 30000);
  const test = () => { if (/replay done/.test(stderr)) { clearTimeout(timer); resolve(true); } };
  test();
  child.stderr.on('data', test);
});
check(done, `heed did not finish the replay: ${stderr.trim()}`);
const code = await new Promise(resolve => {
  child.on('exit', c => resolve(c));
  child.kill('SIGTERM');
});
clearTimeout(deadline);
check(code === 0, `heed monitor exited with ${code}: ${stderr.trim()}`);
const csv = fs.existsSync(events) ? fs.readFileSync(events, 'utf8') : '';
check(/,distraction,/.test(csv), `events.csv has no distraction: ${csv}`);
fs.rmSync(dir, { recursive: true, force: true });
finish();
