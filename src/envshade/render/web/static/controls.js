// Mouse, touch and keyboard: drag to orbit, right/shift/two-finger drag to pan, wheel/pinch
// or +/- to zoom, arrow keys to orbit (shift: pan), R or double-click to reset the view.
// Dropping a .hdr/.exr file anywhere on the page adds it to the environments and shows it.

const ORBIT_DEG_PER_PX = 0.4;
const KEY_DEG = 5;

export function attachControls(viewer, canvas) {
  const o = viewer.orbit;
  const pointers = new Map();
  let last = null;
  const redraw = () => viewer.redraw();
  // Midpoint and spread of two touches.
  const pinch = () => {
    const [a, b] = [...pointers.values()];
    return { mid: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], span: Math.hypot(a[0] - b[0], a[1] - b[1]) };
  };

  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    canvas.focus();
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    last = pointers.size === 2 ? pinch() : null;
  });
  const up = (e) => { pointers.delete(e.pointerId); last = pointers.size === 2 ? pinch() : null; };
  canvas.addEventListener('pointerup', up);
  canvas.addEventListener('pointercancel', up);
  canvas.addEventListener('pointermove', (e) => {
    if (!pointers.has(e.pointerId)) return;
    const prev = pointers.get(e.pointerId);
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    const h = canvas.clientHeight || canvas.height;
    if (pointers.size === 1) {
      const dx = e.clientX - prev[0], dy = e.clientY - prev[1];
      if (e.buttons & 2 || e.buttons & 4 || e.shiftKey) o.pan(dx / h, dy / h);
      else o.rotate(-dx * ORBIT_DEG_PER_PX, dy * ORBIT_DEG_PER_PX);
    } else if (pointers.size === 2) {
      const now = pinch();
      if (last) {
        o.pan((now.mid[0] - last.mid[0]) / h, (now.mid[1] - last.mid[1]) / h);
        if (now.span > 0 && last.span > 0) o.zoom(last.span / now.span);
      }
      last = now;
    }
    redraw();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    o.zoom(Math.exp(e.deltaY * 0.001));
    redraw();
  }, { passive: false });
  canvas.addEventListener('dblclick', () => { o.reset(); redraw(); });
  canvas.addEventListener('keydown', (e) => {
    const step = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] }[e.key];
    if (step && e.shiftKey) o.pan(-step[0] * 0.05, step[1] * 0.05);
    else if (step) o.rotate(step[0] * KEY_DEG, step[1] * KEY_DEG);
    else if (e.key === '+' || e.key === '=') o.zoom(1 / 1.1);
    else if (e.key === '-' || e.key === '_') o.zoom(1.1);
    else if (e.key === 'r' || e.key === 'R') o.reset();
    else return;
    e.preventDefault();
    redraw();
  });

  window.addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('drop'); });
  window.addEventListener('dragleave', () => document.body.classList.remove('drop'));
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    document.body.classList.remove('drop');
    const file = e.dataTransfer && e.dataTransfer.files[0];
    if (file) viewer.upload(file).catch(() => {});
  });
}
