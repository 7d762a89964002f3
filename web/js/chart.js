// Charts: uPlot, installed from npm into web/node_modules by scripts/setup-web and
// served by the server under /vendor/uplot/. Without it the page says how to fix it.

let loading = null;

export function loadUplot() {
  if (!loading) {
    loading = import('/vendor/uplot/uPlot.esm.js')
      .then((m) => {
        const css = document.createElement('link');
        css.rel = 'stylesheet';
        css.href = '/vendor/uplot/uPlot.min.css';
        document.head.prepend(css);
        return m.default;
      })
      .catch(() => null);
  }
  return loading;
}

export const MISSING =
  'Charts are unavailable: the uPlot library is not installed on the server. Run scripts/setup-web (npm ci in web/) and reload.';

/** Tick labels of a log axis: plain numbers in 0.01–1000, else powers of ten. */
const logTicks = (u, splits) => {
  const decades = splits.filter((v) => v > 0 && Math.abs(Math.log10(v) - Math.round(Math.log10(v))) < 1e-9);
  const every = decades.length > 8 ? 2 : 1;
  const seen = new Set();
  return splits.map((v) => {
    if (!(v > 0)) return '';
    const e = Math.round(Math.log10(v));
    if (Math.abs(Math.log10(v) - e) > 1e-9 || e % every !== 0 || seen.has(e)) return '';
    seen.add(e);
    return e >= -2 && e <= 3 ? String(10 ** e >= 1 ? 10 ** e : +(10 ** e).toPrecision(1)) : `1e${e}`;
  });
};

const COLORS = ['#1f6feb', '#d1242f', '#1a7f37', '#8250df', '#bf8700'];

/** A uPlot chart in `el`, sized to its box and resized with it. */
export async function chart(el, { series, data, xLabel, yLabel, logX = false, logY = false, bars = false, height = 220, hooks, cursor, y2, xAxis }) {
  const uPlot = await loadUplot();
  if (!uPlot) {
    el.innerHTML = `<p class="error" role="alert">${MISSING}</p>`;
    return null;
  }
  el.innerHTML = '';
  const width = Math.max(280, el.clientWidth || 600);
  const opts = {
    width,
    height,
    scales: { x: { time: false, distr: logX ? 3 : 1 }, y: { distr: logY ? 3 : 1 } },
    axes: [
      { label: xLabel, stroke: '#444', grid: { stroke: '#eee' }, ...(xAxis ?? {}) },
      { label: yLabel, stroke: '#444', grid: { stroke: '#eee' }, size: 64, values: logY ? logTicks : undefined },
    ],
    series: [
      // The x series names the quantity in the legend (uPlot's default is "Value: --").
      { label: xLabel ?? 'x', value: (u, v) => (v == null ? '–' : Number(v).toPrecision(4)) },
      ...series.map((s, i) => ({
        label: s.label,
        stroke: s.color ?? COLORS[i % COLORS.length],
        width: s.width ?? 1.25,
        fill: bars ? `${s.color ?? COLORS[i % COLORS.length]}99` : undefined,
        // `line: false`: markers only (a point series, e.g. the MTVV).
        paths: bars ? uPlot.paths.bars({ size: [0.9, 30], align: 0 }) : s.line === false ? () => null : undefined,
        points: typeof s.points === 'object' ? s.points : { show: s.points ?? false },
        scale: s.scale ?? 'y',
        dash: s.dash,
      })),
    ],
    legend: { live: true },
    cursor: cursor ?? { drag: { x: true, y: false } },
    hooks: hooks ?? {},
  };
  if (series.some((s) => s.scale === 'y2')) {
    opts.scales.y2 = y2 ?? { range: [0, 1] };
    opts.axes.push({ scale: 'y2', side: 1, label: series.find((s) => s.scale === 'y2').label, grid: { show: false }, size: 56, values: y2?.distr === 3 ? logTicks : undefined });
  }
  if (bars) {
    opts.scales.x.range = (u, min, max) => [min - 0.5, max + 0.5];
    opts.scales.y.range = (u, min, max) => [0, max * 1.08];
  }
  const plot = new uPlot(opts, data, el);
  const ro = new ResizeObserver(() => {
    const w = Math.max(280, el.clientWidth);
    if (Math.abs(w - plot.width) > 4) plot.setSize({ width: w, height });
  });
  ro.observe(el);
  return plot;
}
