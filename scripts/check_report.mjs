// Loads a rocs report from disk in headless chromium and fails on any missing or unrendered
// figure, console error, page error or network request. Usage: node check_report.mjs REPORT SHOT
import { createRequire } from 'node:module';
const require = createRequire(import.meta.url);
const { chromium } = require('playwright-core');

const [report, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const problems = [];
try {
  const page = await browser.newPage({ viewport: { width: 1300, height: 900 } });
  page.on('console', m => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  page.on('pageerror', e => problems.push(`page error: ${e.message}`));
  page.on('request', r => { if (!r.url().startsWith('file:')) problems.push(`network request: ${r.url()}`); });
  await page.goto('file://' + report, { waitUntil: 'load' });
  const expected = Number(await page.getAttribute('body', 'data-figures'));
  const missing = await page.locator('.figure-missing').count();
  if (missing > 0) problems.push(`${missing} figure(s) missing`);
  const figures = page.locator('figure.figure svg');
  const n = await figures.count();
  if (n !== expected) problems.push(`${n} figures rendered, ${expected} expected`);
  for (let i = 0; i < n; i++) {
    const box = await figures.nth(i).boundingBox();
    const shapes = await figures.nth(i).locator('path, polyline, rect, line, text').count();
    if (!box || box.width < 100 || box.height < 100 || shapes < 10) {
      problems.push(`figure ${i + 1} did not render (box ${JSON.stringify(box)}, ${shapes} shapes)`);
    }
  }
  await page.screenshot({ path: shot, fullPage: true });
  console.log(`${n} of ${expected} figures rendered; screenshot ${shot}`);
} finally {
  await browser.close();
}
if (problems.length) {
  for (const p of problems) console.error('FAIL: ' + p);
  process.exit(1);
}
console.log('report check passed');
