// The site's terrain in the 3D view from the atlas's 3D Tiles
// (GET /v1/tiles/tileset.json), drawn by 3d-tiles-renderer and refined by
// screen-space error as the camera moves.
//
// Frames. The tiles' contents are in the site frame W (z up) and only the
// root's transform T_BW places W on the body (api/src/tiles.cpp). The view's
// scene is W in glTF's y-up (the submap meshes' frame, view3d.js), so the
// tiles' group undoes the root transform and turns z-up into y-up:
// group = Y_from_Z * inverse(T_BW); the renderer multiplies in doubles on the
// CPU, so nothing of the body's size reaches the GPU's floats.

import * as THREE from 'three';
import { TilesRenderer } from '3d-tiles-renderer/three';
import { GLTFExtensionsPlugin } from '3d-tiles-renderer/three/plugins';

import { storedToken } from './api.js';
import { CLASS_NAMES, classColour } from './classes.js';
import { slopeColour } from './view3d.js';

const TILESET = '/v1/tiles/tileset.json';

// W (z up) -> the scene (y up): x stays, y = W's z, z = -W's y.
const Y_FROM_Z = new THREE.Matrix4().set(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1);

export class TerrainTiles {
  // `view` is the MeshView whose scene, camera and renderer the tiles share;
  // `draco` its DRACOLoader (one decoder for both).
  constructor(view, draco) {
    this.view = view;
    this.draco = draco;
    this.tiles = null;
    this.colourMode = 'slope';
    this.requested = new Set(); // tile paths asked for ("level/x/y/part.glb"), for the end-to-end test
    this.loaded = 0; // contents loaded and drawn
    this.errors = [];
    this.box = null; // the root's box in the scene, once the tileset is read
    this.onChange = null; // called when something new is drawn
  }

  get active() {
    return this.tiles !== null;
  }

  // Starts drawing the tileset (again, from scratch: a new atlas state or
  // token). Resolves when the tileset JSON is read, with its box in the scene.
  start() {
    this.stop();
    this.requested = new Set();
    this.loaded = 0;
    this.errors = [];
    const tiles = new TilesRenderer(TILESET);
    const token = storedToken();
    tiles.fetchOptions = { cache: 'no-cache', headers: token ? { Authorization: `Bearer ${token}` } : {} };
    tiles.registerPlugin(new GLTFExtensionsPlugin({ dracoLoader: this.draco }));
    tiles.errorTarget = 8;
    tiles.setCamera(this.view.camera);
    tiles.setResolutionFromRenderer(this.view.camera, this.view.renderer);
    tiles.group.matrixAutoUpdate = false;
    this.view.scene.add(tiles.group);
    this.tiles = tiles;
    tiles.addEventListener('tile-download-start', ({ url }) => {
      const path = new URL(url, location.href).pathname.replace(/^\/v1\/tiles\//, '');
      this.requested.add(path);
    });
    tiles.addEventListener('load-model', ({ scene }) => {
      this.prepare(scene);
      ++this.loaded;
    });
    tiles.addEventListener('load-error', ({ error, url }) => {
      this.errors.push(`${url}: ${error && error.message}`);
    });
    tiles.addEventListener('needs-update', () => this.view.requestRender());
    const ready = new Promise((resolve, reject) => {
      tiles.addEventListener('load-root-tileset', ({ tileset }) => {
        this.place(tileset);
        resolve(this.box);
      });
      tiles.addEventListener('load-error', ({ error, tile }) => {
        if (!tile) reject(error);
      });
    });
    this.view.beforeRender = () => {
      if (!tiles.group.visible) return; // hidden: no downloads either
      this.view.camera.updateMatrixWorld();
      tiles.setResolutionFromRenderer(this.view.camera, this.view.renderer);
      tiles.update();
    };
    this.view.requestRender();
    return ready;
  }

  stop() {
    if (!this.tiles) return;
    this.view.scene.remove(this.tiles.group);
    this.tiles.dispose();
    this.tiles = null;
    this.view.beforeRender = null;
    this.box = null;
  }

  setVisible(visible) {
    if (this.tiles) this.tiles.group.visible = visible;
    this.view.requestRender();
  }

  // The group's matrix from the root's transform, and the root's box in the scene.
  place(tileset) {
    const group = this.tiles.group;
    const root = tileset.root;
    const T_BW = new THREE.Matrix4();
    if (Array.isArray(root.transform)) T_BW.fromArray(root.transform);
    group.matrix.copy(Y_FROM_Z).multiply(T_BW.clone().invert());
    group.matrixWorldNeedsUpdate = true;
    group.updateMatrixWorld(true);
    const b = root.boundingVolume.box; // centre, then half-axes (W, aligned)
    const min = new THREE.Vector3(b[0] - b[3], b[1] - b[7], b[2] - b[11]);
    const max = new THREE.Vector3(b[0] + b[3], b[1] + b[7], b[2] + b[11]);
    this.box = new THREE.Box3(min, max).applyMatrix4(Y_FROM_Z);
  }

  // A loaded content's materials: vertex colours from its _SLOPE_DEG or
  // _CLASS attribute (the GLB writer's, storage/export.hpp), lit per face.
  prepare(scene) {
    scene.traverse((node) => {
      if (!node.isMesh) return;
      const geometry = node.geometry;
      const count = geometry.getAttribute('position').count;
      if (!geometry.getAttribute('color')) {
        geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(count * 3), 3));
      }
      for (const m of Array.isArray(node.material) ? node.material : [node.material]) m.dispose();
      node.material = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide, flatShading: true });
      this.colourMesh(node);
    });
    if (this.onChange) this.onChange();
  }

  colourMesh(node) {
    const geometry = node.geometry;
    const colour = geometry.getAttribute('color');
    const slope = geometry.getAttribute('_slope_deg');
    const cls = geometry.getAttribute('_class');
    const c = new THREE.Color();
    for (let i = 0; i < colour.count; ++i) {
      if (this.colourMode === 'class' && cls) {
        const k = Math.round(cls.getX(i));
        c.set(classColour(k >= 0 && k < CLASS_NAMES.length ? CLASS_NAMES[k] : null));
      } else if (slope) {
        slopeColour(slope.getX(i), c);
      } else {
        c.set('#9aa3ad');
      }
      colour.setXYZ(i, c.r, c.g, c.b);
    }
    colour.needsUpdate = true;
  }

  setColourMode(mode) {
    this.colourMode = mode;
    if (!this.tiles) return;
    this.tiles.group.traverse((node) => {
      if (node.isMesh && node.geometry.getAttribute('color')) this.colourMesh(node);
    });
    this.view.requestRender();
  }
}
