// The 3D view: submap meshes as Draco-compressed GLB in the site frame
// (GET /v1/submaps/{id}/mesh?format=glb&frame=site: the vertices relative to
// a local origin that the node matrix adds back with glTF's z-up -> y-up), in
// an orbitable three.js scene, coloured per triangle by slope or by the
// submap's class.

import * as THREE from 'three';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { getBytes } from './api.js';
import { classColour, classOf } from './classes.js';
import { LruCache } from './lru.js';

// Slope ramp, degrees -> colour: blue (level) through green and yellow to
// red at 45 degrees and steeper; the page's legend shows the same stops.
const RAMP = [
  [0, new THREE.Color('#2f7fd8')],
  [11.25, new THREE.Color('#3fbf7f')],
  [22.5, new THREE.Color('#e8d84a')],
  [33.75, new THREE.Color('#e8803a')],
  [45, new THREE.Color('#d8344a')],
];

export function slopeColour(slope_deg, out) {
  const s = Math.min(Math.max(slope_deg, 0), 45);
  for (let i = 1; i < RAMP.length; ++i) {
    if (s <= RAMP[i][0]) {
      const [a, ca] = RAMP[i - 1];
      const [b, cb] = RAMP[i];
      return out.copy(ca).lerp(cb, (s - a) / (b - a));
    }
  }
  return out.copy(RAMP[RAMP.length - 1][1]);
}

// Per triangle of a non-indexed geometry in world space: its slope, the
// angle between its unit normal and W's +z (glTF's +y), 0..90 degrees
// whatever the winding (DESIGN.md's slope statistic).
function triangleSlopes(geometry, matrixWorld) {
  const pos = geometry.getAttribute('position');
  const count = pos.count / 3;
  const slopes = new Float32Array(count);
  const a = new THREE.Vector3();
  const b = new THREE.Vector3();
  const c = new THREE.Vector3();
  for (let t = 0; t < count; ++t) {
    a.fromBufferAttribute(pos, 3 * t).applyMatrix4(matrixWorld);
    b.fromBufferAttribute(pos, 3 * t + 1).applyMatrix4(matrixWorld);
    c.fromBufferAttribute(pos, 3 * t + 2).applyMatrix4(matrixWorld);
    c.sub(b);
    a.sub(b);
    c.cross(a);
    const len = c.length();
    slopes[t] = len > 0 ? (Math.acos(Math.min(1, Math.abs(c.y) / len)) * 180) / Math.PI : 0;
  }
  return slopes;
}

// Frees the GPU buffers and programs of a loaded submap's meshes.
function disposeObject(object) {
  object.traverse((node) => {
    if (!node.isMesh) return;
    node.geometry.dispose();
    for (const m of Array.isArray(node.material) ? node.material : [node.material]) m.dispose();
  });
}

// Submaps whose meshes stay loaded after they leave the view, the least
// recently shown evicted first: a box selection's worth twice over.
const CACHE_LIMIT = 24;

export class MeshView {
  constructor(canvas, { cacheLimit = CACHE_LIMIT } = {}) {
    this.canvas = canvas;
    // preserveDrawingBuffer: the picture can be read back (a test checks
    // the canvas is not blank) at the price of a copy per frame.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#151920');
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 2000);
    this.camera.position.set(20, 30, 40);
    this.scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x3a3028, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(-40, 80, -30); // high in the north-west, as the hillshade
    this.scene.add(sun);
    this.content = new THREE.Group();
    this.scene.add(this.content);
    this.grid = null;
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.render());
    this.colourMode = 'slope';
    // "id-version" -> Promise<{object, meshes, submap}>; what is shown, or
    // asked for by the latest show(), is never evicted.
    this.wanted = new Set();
    this.shownKeys = new Set();
    this.disposed = 0; // evicted submaps whose meshes were freed (for the end-to-end test)
    this.cache = new LruCache(cacheLimit, {
      canEvict: (key) => !this.wanted.has(key) && !this.shownKeys.has(key),
      onEvict: (key, promise) => {
        promise.then(
          (item) => {
            disposeObject(item.object);
            ++this.disposed;
          },
          () => {},
        );
      },
    });
    this.shown = [];
    this.generation = 0;
    const draco = new DRACOLoader();
    draco.setDecoderPath('/assets/');
    draco.setWorkerLimit(2);
    this.draco = draco; // shared with the terrain's tiles (terrain.js)
    this.beforeRender = null; // called before each frame (the tiles' update)
    this.renderQueued = false;
    this.loader = new GLTFLoader();
    this.loader.setDRACOLoader(draco);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const w = Math.max(1, this.canvas.clientWidth);
    const h = Math.max(1, this.canvas.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    if (this.beforeRender) this.beforeRender();
    this.renderer.render(this.scene, this.camera);
  }

  // A render at the next animation frame, however often it is asked for.
  requestRender() {
    if (this.renderQueued) return;
    this.renderQueued = true;
    requestAnimationFrame(() => {
      this.renderQueued = false;
      this.render();
    });
  }

  setCacheLimit(limit) {
    this.cache.setLimit(limit);
  }

  async load(submap) {
    const key = `${submap.id}-${submap.version}`;
    const cached = this.cache.get(key);
    if (cached) return cached;
    const promise = (async () => {
      const bytes = await getBytes(`/v1/submaps/${submap.id}/mesh`, { format: 'glb', frame: 'site' });
      const gltf = await this.loader.parseAsync(bytes, '');
      const object = gltf.scene;
      object.updateMatrixWorld(true);
      const meshes = [];
      object.traverse((node) => {
        if (!node.isMesh) return;
        const geometry = node.geometry.index ? node.geometry.toNonIndexed() : node.geometry;
        if (geometry !== node.geometry) node.geometry.dispose();
        geometry.computeVertexNormals();
        const slopes = triangleSlopes(geometry, node.matrixWorld);
        geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(slopes.length * 9), 3));
        node.geometry = geometry;
        for (const m of Array.isArray(node.material) ? node.material : [node.material]) m.dispose();
        node.material = new THREE.MeshLambertMaterial({
          vertexColors: true,
          side: THREE.DoubleSide,
          flatShading: true,
        });
        meshes.push({ node, slopes });
      });
      return { object, meshes, submap, key };
    })();
    this.cache.set(key, promise);
    promise.catch(() => this.cache.delete(key));
    return promise;
  }

  // Shows exactly `submaps` (loading what is not cached), framing them when
  // `frame` is true. Resolves when they are drawn; a later call wins.
  async show(submaps, { frame = true } = {}) {
    const generation = ++this.generation;
    this.wanted = new Set(submaps.map((s) => `${s.id}-${s.version}`));
    const loaded = await Promise.all(submaps.map((s) => this.load(s)));
    if (generation !== this.generation) return false;
    this.content.clear();
    for (const item of loaded) {
      this.colour(item);
      this.content.add(item.object);
    }
    this.shown = loaded;
    this.shownKeys = new Set(loaded.map((item) => item.key));
    this.cache.evict(); // what was shown before may go now
    if (frame && loaded.length) this.frame();
    this.render();
    return true;
  }

  // With several submaps shown, the others fade so that `id`'s stands out.
  highlight(id) {
    const several = this.shown.length > 1;
    for (const item of this.shown) {
      const faded = several && id !== null && item.submap.id !== id;
      for (const { node } of item.meshes) {
        node.material.transparent = faded;
        node.material.opacity = faded ? 0.35 : 1;
        node.material.depthWrite = !faded;
        node.material.needsUpdate = true;
      }
    }
    this.render();
  }

  setColourMode(mode) {
    this.colourMode = mode;
    for (const item of this.shown) this.colour(item);
    this.render();
  }

  colour(item) {
    const c = new THREE.Color();
    const ofClass = new THREE.Color(classColour(classOf(item.submap)));
    for (const { node, slopes } of item.meshes) {
      const attr = node.geometry.getAttribute('color');
      for (let t = 0; t < slopes.length; ++t) {
        if (this.colourMode === 'class') c.copy(ofClass);
        else slopeColour(slopes[t], c);
        for (let k = 0; k < 3; ++k) attr.setXYZ(3 * t + k, c.r, c.g, c.b);
      }
      attr.needsUpdate = true;
    }
  }

  frame() {
    this.frameBox(new THREE.Box3().setFromObject(this.content));
  }

  // Frames `box` (in the scene) from the south and above, with a 5 m grid under it.
  frameBox(box) {
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.5);
    const distance = radius / Math.sin((this.camera.fov * Math.PI) / 360);
    // From the south and above (glTF +z is W's south).
    const dir = new THREE.Vector3(0.35, 0.75, 0.9).normalize();
    this.camera.position.copy(centre).addScaledVector(dir, distance * 0.7);
    this.camera.near = Math.max(distance / 500, 0.01);
    this.camera.far = distance * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    if (this.grid) this.scene.remove(this.grid);
    const size = Math.ceil((radius * 2) / 5) * 5;
    this.grid = new THREE.GridHelper(size, size / 5, 0x3a4250, 0x262c36); // 5 m cells
    this.grid.position.set(centre.x, box.min.y - 0.02, centre.z);
    this.scene.add(this.grid);
  }

  // The fraction of the canvas's pixels that show a coloured surface (the
  // background and the grid are grey): 0 for a blank view. For the
  // end-to-end test.
  drawnFraction() {
    this.render();
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    const pixels = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    let drawn = 0;
    for (let i = 0; i < pixels.length; i += 4) {
      const r = pixels[i];
      const g = pixels[i + 1];
      const b = pixels[i + 2];
      if (Math.max(r, g, b) - Math.min(r, g, b) > 40) ++drawn;
    }
    return drawn / (w * h);
  }
}
