// Opens a heed HTML report in Debian's headless Chromium (through playwright-core) and checks
// that every figure rendered with data marks, that the driver table has one row per driver,
// that the page makes no network request and logs no console error; saves a screenshot of the
// first screen.
//   node tools/browser/check_report.mjs REPORT.html --drivers N --screenshot OUT.png
// Prints "N passed, M failed" and exits non-zero on any failure (or when Chromium is missing).
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const args = process.argv.slice(2);
const report = path.resolve(args[0]);
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
const drivers = Number(opt('--drivers', '0'));
const shot = opt('--screenshot', path.join(path.dirname(report), 'report-first-screen.png'));
const exe = process.env.CHROMIUM || '/usr/bin/chromium';

let passed = 0, failed = 0;
const check = (ok, what) => {
  if (ok) { passed++; } else { failed++; console.log(`FAIL ${what}`); }
};

if (!fs.existsSync(exe)) {
  console.log(`check_report: ${exe} not found (install Debian's chromium: scripts/setup.sh)`);
  console.log('0 passed, 1 failed');
  process.exit(1);
}
if (!fs.existsSync(report)) {
  console.log(`check_report: ${report} does not exist`);
  console.log('0 passed, 1 failed');
  process.exit(1);
}
const browser = await chromium.launch({
  executablePath: exe,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  const errors = [];
  const requests = [];
  page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', e => errors.push(String(e)));
  page.on('request', r => { if (!r.url().startsWith('file:')) requests.push(r.url()); });
  await page.goto('file://' + report, { waitUntil: 'load' });
  const figs = await page.$$eval('svg.fig', els => els.map(e => ({
    cls: e.getAttribute('class'),
    marks: Number(e.getAttribute('data-marks')),
    children: e.childElementCount,
    w: e.getBoundingClientRect().width,
    h: e.getBoundingClientRect().height,
  })));
  check(figs.length > 0, 'no figure at all');
  for (const kind of ['fig-breakdown', 'fig-route', 'fig-head', 'fig-topdown', 'fig-angles']) {
    check(figs.some(f => f.cls.includes(kind)), `no ${kind} figure`);
  }
  for (const [i, f] of figs.entries()) {
    check(f.marks > 0 && f.children > 0 && f.w > 50 && f.h > 50,
          `figure ${i} (${f.cls}) is empty or not rendered: ${JSON.stringify(f)}`);
  }
  const rows = await page.$$eval('#drivers tbody tr', r => r.length);
  if (drivers > 0) check(rows === drivers, `driver table has ${rows} rows, expected ${drivers}`);
  const caseRows = await page.$$eval('#cases tbody tr', r => r.length);
  check(caseRows > 0, 'the numbers table is empty');
  // A case number links to its section.
  const link = await page.$('#cases tbody tr a');
  if (link) {
    const href = await link.getAttribute('href');
    check(href && (await page.$(href)) !== null, `case link ${href} has no target`);
  }
  check(errors.length === 0, `console errors: ${errors.join(' | ')}`);
  check(requests.length === 0, `network requests: ${requests.join(' ')}`);
  await page.screenshot({ path: shot });
  check(fs.existsSync(shot) && fs.statSync(shot).size > 10000, `screenshot ${shot} missing`);
  console.log(`${figs.length} figures, ${rows} driver rows, ${caseRows} cases; screenshot ${shot}`);
} finally {
  await browser.close();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
