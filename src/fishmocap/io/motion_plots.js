// The motion plots of the viewer page and the run report (motion_plots.h):
// one row per quantity over the frames, every fish in its colour, the shown
// frame marked by a vertical cursor, and the frames whose params.csv status
// is doubtful marked on each row's time axis. A click on a row picks the
// frame under the pointer.
//
// colourById(ids) gives the fish colours. createMotionPlots(container, data, {colourOf, onPick}) draws the rows into
// `container` (an element that is given its width by the page) from `data`,
// the JSON of MotionPlotJson, and returns
//   {rows, first, last, setFrame(frame), clientPoint(row, frame)}:
// rows[i] = {key, label, unit, series: [{fish, frame: [...], value: [...]}]}
// holds the values each line row draws, in the units of kinematics.csv and
// params.csv (before the row's display scale); heat-map and status rows have
// empty series. clientPoint gives the viewport pixel [x, y] of `frame` in the
// middle of row i. onPick(frame) is called with the frame under a click.

// Line rows: the key of the plotted array and its display scale (file units to shown units).
const LINE_ROWS = [
  { key: 'speed_m_s', source: 'kinematics', label: 'speed', unit: 'm/s', scale: 1 },
  { key: 'tail_beat_hz', source: 'kinematics', label: 'tail-beat frequency', unit: 'Hz', scale: 1 },
  { key: 'tail_amplitude_m', source: 'kinematics', label: 'tail-beat amplitude', unit: 'mm', scale: 1000 },
  { key: 'curvature_1_m', source: 'kinematics', label: 'body curvature', unit: '1/m', scale: 1 },
  { key: 'depth_m', source: 'kinematics', label: 'depth below the surface', unit: 'mm', scale: 1000 },
];
// σ rows: several params.csv columns per fish, told apart by the dash pattern.
const SIGMA_ROWS = [
  { keys: ['sigma_x_mm', 'sigma_y_mm', 'sigma_z_mm'], label: 'σ position x, y, z (solid, dashed, dotted)', unit: 'mm' },
  { keys: ['sigma_yaw_deg', 'sigma_pitch_deg'], label: 'σ yaw, pitch (solid, dashed)', unit: '°' },
];
const DASHES = [[], [5, 3], [1, 2]];
// The fish colours (0xRRGGBB), by the fish's place in the page's list.
const PALETTE = [0xd0402b, 0x2b8f3c, 0x7b3fb8, 0xd08a00, 0x008a9a, 0x9a2060];
// The colour of each fish id of `ids` (in page order); an unknown id gets the first colour.
export function colourById(ids) {
  return (id) => PALETTE[Math.max(0, ids.indexOf(id)) % PALETTE.length];
}
// The statuses marked on the time axis, and their colours.
export const STATUS_COLOURS = {
  reinitialised: '#1f6fd0', depth_uncertain: '#f0d060', uncertain: '#e69500', ambiguous: '#9b59b6', lost: '#d00000',
  no_silhouette: '#888888', no_input: '#888888',
};
const LEFT = 64, RIGHT = 8, ROW_HEIGHT = 64, HEAT_ROW_HEIGHT = 48, TOP = 14, BOTTOM = 6;

const css = (colour) => '#' + colour.toString(16).padStart(6, '0');
const finite = (values) => values.filter((v) => v !== null && Number.isFinite(v));
const format = (v) => (Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(3));

// A heat-map colour for t in [0, 1]: pale yellow through orange to dark red.
function heat(t) {
  const stops = [[255, 255, 224], [253, 174, 97], [215, 48, 39], [103, 0, 13]];
  const x = Math.max(0, Math.min(1, t)) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2), f = x - i;
  return stops[i].map((c, k) => Math.round(c + f * (stops[i + 1][k] - c)));
}

export function createMotionPlots(container, data, { colourOf, onPick }) {
  const frames = data.fish.flatMap((fish) => [...fish.kinematics.frame, ...fish.params.frame]);
  const first = Math.min(...frames), last = Math.max(...frames);
  const rows = [];
  for (const spec of LINE_ROWS) {
    rows.push({ key: spec.key, label: spec.label, unit: spec.unit, kind: 'lines', height: ROW_HEIGHT,
                series: data.fish.map((fish) => ({ fish: fish.id, dash: 0, scale: spec.scale,
                                                   frame: fish[spec.source].frame,
                                                   value: fish[spec.source][spec.key] })) });
  }
  for (const fish of data.fish) {
    rows.push({ key: 'spine_curvature_1_m', label: `curvature along the spine, fish ${fish.id} (head at the top)`,
                unit: '1/m', kind: 'heat', height: HEAT_ROW_HEIGHT, fish, series: [] });
  }
  for (const spec of SIGMA_ROWS) {
    rows.push({ key: spec.keys.join(','), label: spec.label, unit: spec.unit, kind: 'lines', height: ROW_HEIGHT,
                series: data.fish.flatMap((fish) => spec.keys.map((key, dash) => (
                  { fish: fish.id, key, dash, scale: 1, frame: fish.params.frame, value: fish.params[key] }))) });
  }
  rows.push({ key: 'status', label: 'status: ' + Object.keys(STATUS_COLOURS).join(', '), unit: '', kind: 'status',
              height: 14 * data.fish.length + TOP + BOTTOM, series: [] });
  const heatMax = Math.max(1e-9, ...data.fish.flatMap((fish) => finite(fish.kinematics.spine_curvature_1_m.flat())));

  container.style.position = 'relative';
  const canvases = rows.map((row) => {
    const canvas = document.createElement('canvas');
    canvas.style.display = 'block';
    canvas.style.width = '100%';
    canvas.style.height = row.height + 'px';
    canvas.style.cursor = 'crosshair';
    canvas.addEventListener('click', (event) => onPick(frameAt(event.offsetX, canvas.clientWidth)));
    container.appendChild(canvas);
    return canvas;
  });
  const cursor = document.createElement('div');
  cursor.style.cssText = 'position:absolute;top:0;bottom:0;width:1px;background:#000;pointer-events:none';
  container.appendChild(cursor);

  const span = Math.max(last - first, 1);
  const xOf = (frame, width) => LEFT + (frame - first) / span * (width - LEFT - RIGHT);
  function frameAt(x, width) {
    const f = Math.round(first + (x - LEFT) / (width - LEFT - RIGHT) * span);
    return Math.max(first, Math.min(last, f));
  }

  // The frames of each fish with a marked status, drawn as ticks at the bottom of a row.
  function drawStatusTicks(context, width, top, height) {
    for (const fish of data.fish) {
      fish.params.status.forEach((status, i) => {
        const colour = STATUS_COLOURS[status];
        if (!colour) return;
        context.fillStyle = colour;
        const x = xOf(fish.params.frame[i], width);
        context.fillRect(x - 0.5, top, Math.max(1, (width - LEFT - RIGHT) / span), height);
      });
    }
  }

  function drawLines(context, row, width, height) {
    const values = row.series.flatMap((s) => finite(s.value).map((v) => v * s.scale));
    let low = Math.min(0, ...values), high = Math.max(...values, low + 1e-9);
    if (values.length === 0) high = 1;
    const yOf = (v) => TOP + (1 - (v - low) / (high - low)) * (height - TOP - BOTTOM);
    context.fillStyle = '#555';
    context.fillText(format(high), 4, TOP + 8);
    context.fillText(format(low), 4, height - BOTTOM);
    if (values.length === 0) context.fillText('no values', LEFT + 8, height / 2 + 4);
    for (const s of row.series) {
      context.strokeStyle = css(colourOf(s.fish));
      context.setLineDash(DASHES[s.dash]);
      context.lineWidth = 1.2;
      context.beginPath();
      let open = false;
      s.value.forEach((v, i) => {
        const joined = open && s.frame[i] === s.frame[i - 1] + 1;
        if (v === null || !Number.isFinite(v)) {
          open = false;
          return;
        }
        const x = xOf(s.frame[i], width), y = yOf(v * s.scale);
        if (joined) context.lineTo(x, y);
        else context.moveTo(x, y);
        open = true;
      });
      context.stroke();
      // A value without a neighbour to join as a dot.
      const known = (i) => i >= 0 && i < s.value.length && s.value[i] !== null && Number.isFinite(s.value[i]);
      const joins = (i, j) => known(j) && Math.abs(s.frame[j] - s.frame[i]) === 1;
      context.fillStyle = context.strokeStyle;
      s.value.forEach((v, i) => {
        if (known(i) && !joins(i, i - 1) && !joins(i, i + 1)) {
          context.fillRect(xOf(s.frame[i], width) - 1.5, yOf(v * s.scale) - 1.5, 3, 3);
        }
      });
    }
    context.setLineDash([]);
    drawStatusTicks(context, width, height - BOTTOM, BOTTOM);
  }

  function drawHeat(context, row, width, height) {
    const k = row.fish.kinematics;
    const joints = Math.max(1, ...k.spine_curvature_1_m.map((c) => c.length));
    const image = context.createImageData(span + 1, joints);
    k.spine_curvature_1_m.forEach((column, i) => {
      column.forEach((value, j) => {
        const [r, g, b] = heat(value / heatMax);
        const p = 4 * (j * (span + 1) + (k.frame[i] - first));
        image.data.set([r, g, b, 255], p);
      });
    });
    const bitmap = document.createElement('canvas');
    bitmap.width = span + 1;
    bitmap.height = joints;
    bitmap.getContext('2d').putImageData(image, 0, 0);
    context.imageSmoothingEnabled = false;
    context.drawImage(bitmap, LEFT, TOP, width - LEFT - RIGHT, height - TOP - BOTTOM);
    context.fillStyle = '#555';
    context.fillText('0 … ' + format(heatMax), 4, TOP + 8);
    drawStatusTicks(context, width, height - BOTTOM, BOTTOM);
  }

  function drawStatus(context, width) {
    data.fish.forEach((fish, lane) => {
      const top = TOP + 14 * lane;
      context.fillStyle = css(colourOf(fish.id));
      context.fillText(`fish ${fish.id}`, 4, top + 10);
      context.fillStyle = '#eee';
      context.fillRect(LEFT, top + 2, width - LEFT - RIGHT, 10);
      fish.params.status.forEach((status, i) => {
        const colour = STATUS_COLOURS[status];
        if (!colour) return;
        context.fillStyle = colour;
        context.fillRect(xOf(fish.params.frame[i], width) - 0.5, top + 2, Math.max(1, (width - LEFT - RIGHT) / span), 10);
      });
    });
  }

  function draw() {
    rows.forEach((row, r) => {
      const canvas = canvases[r];
      const width = canvas.clientWidth, height = row.height, scale = window.devicePixelRatio || 1;
      canvas.width = Math.round(width * scale);
      canvas.height = Math.round(height * scale);
      const context = canvas.getContext('2d');
      context.scale(scale, scale);
      context.font = '11px sans-serif';
      context.fillStyle = '#fff';
      context.fillRect(0, 0, width, height);
      context.fillStyle = '#222';
      context.fillText(row.label + (row.unit ? ` (${row.unit})` : ''), LEFT, 11);
      context.strokeStyle = '#ccc';
      context.strokeRect(LEFT, TOP, width - LEFT - RIGHT, height - TOP - BOTTOM);
      if (row.kind === 'lines') drawLines(context, row, width, height);
      else if (row.kind === 'heat') drawHeat(context, row, width, height);
      else drawStatus(context, width);
    });
    setFrame(shown);
  }

  let shown = first;
  function setFrame(frame) {
    shown = frame;
    cursor.style.left = xOf(frame, container.clientWidth) + 'px';
  }
  new ResizeObserver(draw).observe(container);
  draw();
  return {
    rows: rows.map(({ key, label, unit, series }) => ({
      key, label, unit, series: series.map(({ fish, key: column, frame, value }) => ({ fish, column, frame, value })),
    })),
    first,
    last,
    setFrame,
    get frame() { return shown; },
    clientPoint(row, frame) {
      const box = canvases[row].getBoundingClientRect();
      return [box.left + xOf(frame, box.width), box.top + rows[row].height / 2];
    },
  };
}
