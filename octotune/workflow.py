"""The bodies of the workflow's jobs, and the DAG-time helpers of ``rules/common.smk``.

Each ``*_job`` function is what one Snakemake rule does: the scripts in ``scripts/`` only unpack
``snakemake.input/params/output`` and call it.  Every output is written atomically.
"""

from __future__ import annotations

import contextlib
import json
import logging
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from . import OCTOMAP_PARAMETERS, POINT_CLOUD_PARAMETERS, SPECKLE_PARAMETERS
from . import params as P
from .errors import InputError
from .fileio import atomic_open, atomic_path, write_parquet

log = logging.getLogger("octotune")

COUNT_COLUMNS = ["TP", "FP", "TN", "FN"]


# ----------------------------------------------------------------------------------------------- DAG time
def _stable_seed(*parts):
    """A seed from text and integers that does not depend on Python's hash randomisation."""
    return zlib.crc32("\x1f".join(map(str, parts)).encode()) & 0x7FFFFFFF


def synth_params(name, synth_config):
    """Renderer arguments of the synthetic data set ``name`` = ``<environment>-<texture>-<layout>``."""
    try:
        environment, texture, layout = name.split("-")
    except ValueError:
        raise InputError(f"not a synthetic data set name: {name!r} (expected environment-texture-layout)") from None
    keys = ("width", "height", "frames", "keyframes", "slam_drift", "slam_jitter")
    out = {k: synth_config[k] for k in keys if k in synth_config}
    out.update(environment=environment, texture=texture, layout=layout,
               seed=_stable_seed(synth_config["seed"], name))
    return out


def split(datasets, analysis_config):
    """(train, test) lists of data set names: the seeded 70/30 split."""
    from .analysis import split_datasets

    train, test = split_datasets(datasets, analysis_config["train_fraction"], analysis_config["split_seed"])
    return list(train), list(test)


def selected_ranks(n_cloud_sets, analysis_config):
    from .analysis import selected_ranks as ranks

    return [int(r) for r in ranks(n_cloud_sets, analysis_config["ranks"], analysis_config["rank_reference"])]


def split_cloud_set_id(cloud_set):
    """(matcher id, speckle id) of a cloud set id."""
    matcher, dw, dv = cloud_set.rsplit("_", 2)
    return matcher, f"{dw}_{dv}"


def sampled_cloud_sets(datasets, cloud_sets, config):
    """Per data set, the cloud sets verified against graph2tree and those mapped with the defaults."""
    out = {}
    for name in datasets:
        rng = np.random.default_rng(_stable_seed(config["verification"]["seed"], name))
        order = [cloud_sets[i] for i in rng.permutation(len(cloud_sets))]
        n_verify = min(config["verification"]["cloud_sets_per_dataset"], len(order))
        n_maps = min(config["octomap_runs"]["cloud_sets_per_dataset"], len(order))
        out[name] = {"verify": sorted(order[:n_verify]), "maps": sorted(order[:n_maps])}
    return out


def verification_settings(dataset, cloud_set, config):
    """OctoMap's defaults and a seeded sample of the reduction grid's settings, as dicts."""
    grid = P.octomap_settings(config["mapping"]["grid"])
    rng = np.random.default_rng(_stable_seed(config["verification"]["seed"], dataset, cloud_set))
    n = min(config["verification"]["settings"], len(grid))
    rows = [config["mapping"]["defaults"]]
    rows += [dict(zip(P.MAPPING_GRID_KEYS, map(float, grid[i]))) for i in sorted(rng.choice(len(grid), n, replace=False))]
    return [{k: float(r[k]) for k in P.MAPPING_GRID_KEYS} for r in rows]


def reduction_pair_spec(dataset, datasets, config):
    """What a reduction job needs to find its pairs: grids, seed and the data set's group (eq. 13)."""
    return {"dataset_index": sorted(datasets).index(dataset), "n_datasets": len(datasets),
            "seed": config["reduction"]["seed"],
            "point_cloud_grid": config["point_cloud"]["grid"], "mapping_grid": config["mapping"]["grid"],
            "resolution": config["mapping"]["resolution"]}


def run_info(config, datasets, train, test, cloud_sets):
    c = P.counts(config)
    return {"datasets": list(datasets), "train": list(train), "test": list(test),
            "cloud_sets": len(cloud_sets), "reduction_settings": c["reduction_settings"],
            "optimisation_settings": c["optimisation_settings"], "pairs_per_dataset": c["pairs_per_dataset"],
            "width": config["datasets"]["synthetic"]["width"], "height": config["datasets"]["synthetic"]["height"],
            "keyframes": config["datasets"]["synthetic"]["keyframes"]}


# ----------------------------------------------------------------------------------------------- helpers
@contextlib.contextmanager
def job_log(path):
    """Send the job's log records and warnings to ``path``; a failure's traceback goes there too."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    logging.captureWarnings(True)
    try:
        yield log
    except BaseException:
        log.exception("job failed")
        raise
    finally:
        root.removeHandler(handler)
        handler.close()


def trace_paths_by_cloud_set(paths):
    """Map cloud set id -> trace path for paths ``.../traces/<dataset>/<matcher>/<speckle>.npz``."""
    return {f"{Path(p).parent.name}_{Path(p).stem}": str(p) for p in paths}


def _count_rows(counts):
    """DataFrame columns TP FP TN FN (int64) and TPR FDR (float64) of counts (N, 4)."""
    from .classify import rates

    counts = np.asarray(counts, dtype=np.int64).reshape(-1, 4)
    tpr, fdr = rates(counts)
    out = {name: counts[:, i] for i, name in enumerate(COUNT_COLUMNS)}
    out.update(TPR=tpr, FDR=fdr)
    return out


def _keyframe_inputs(dataset_dir, keyframes_path):
    """(image path pairs, poses (K, 4, 4), frame names) of a data set's keyframes."""
    from .join import poses, read_keyframes

    df = read_keyframes(keyframes_path)
    root = Path(dataset_dir)
    pairs = [(root / l, root / r) for l, r in zip(df["left"], df["right"])]
    return pairs, poses(df), [str(root / l) for l in df["left"]]


def _clouds(dataset_dir, keyframes_path, matcher, speckles, point_cloud):
    """Scans of every speckle variant of one matcher setting: {(d_w, d_v): [(origin, points), ...]}."""
    from .dataset import load_dataset
    from .stereo import keyframe_clouds

    info = load_dataset(dataset_dir)
    pairs, poses, names = _keyframe_inputs(dataset_dir, keyframes_path)
    speckle_pairs = [(s["speckle_window_size"], s["speckle_range"]) for s in speckles]
    return info, keyframe_clouds(pairs, poses, info.camera, matcher, speckle_pairs,
                                 depth_cut=point_cloud["depth_cut"], voxel_size=point_cloud["voxel_size"],
                                 colour=point_cloud["colour"], frame_names=names)


def _cloud_set_scans(dataset_dir, keyframes_path, cloud_set, point_cloud):
    """Scans of one cloud set (a dict of the nine point cloud parameters), one per keyframe."""
    speckle = {k: cloud_set[k] for k in SPECKLE_PARAMETERS}
    matcher = {k: v for k, v in cloud_set.items() if k not in SPECKLE_PARAMETERS}
    _, clouds = _clouds(dataset_dir, keyframes_path, matcher, [speckle], point_cloud)
    return clouds[(speckle["speckle_window_size"], speckle["speckle_range"])]


# ----------------------------------------------------------------------------------------------- jobs
def synth_job(out_dir, synth):
    from .synth import render_dataset

    args = dict(synth)
    render_dataset(out_dir, args.pop("environment"), args.pop("texture"), args.pop("layout"), args.pop("seed"),
                   **args)


def join_job(dataset_dir, out, tolerance=None):
    from .join import join_keyframes, write_keyframes

    df = join_keyframes(dataset_dir, tolerance=tolerance)
    write_keyframes(df, out)
    log.info("%d keyframes joined to their images", len(df))


def stereo_clouds_job(dataset_dir, keyframes_path, matcher, speckles, point_cloud, mapping, trace_outputs,
                      naive_output, dataset_name):
    """One matcher setting: SGBM once per keyframe, the speckle variants, a trace and naive map each."""
    from .classify import Classifier
    from .groundtruth import ground_truth_occupied_keys
    from .replay import naive_occupancy, save_trace, trace

    info, clouds = _clouds(dataset_dir, keyframes_path, matcher, speckles, point_cloud)
    outputs = trace_paths_by_cloud_set(trace_outputs)
    truth = ground_truth_occupied_keys(info, mapping["resolution"])
    rows = []
    for speckle in speckles:
        cloud_params = {**matcher, **speckle}
        cloud_set = P.cloud_set_id(cloud_params)
        scans = clouds[(speckle["speckle_window_size"], speckle["speckle_range"])]
        tr = trace(scans, mapping["resolution"], mapping["max_range"])
        save_trace(outputs[cloud_set], tr)
        counts = Classifier(tr.keys, info, mapping["resolution"], occupied_keys=truth).counts(naive_occupancy(tr))
        rows.append({"dataset": dataset_name, "cloud_set": cloud_set,
                     **{p: cloud_params[p] for p in POINT_CLOUD_PARAMETERS},
                     "n_points": int(sum(len(pts) for _, pts in scans)), "n_voxels": int(len(tr.keys)),
                     **{k: v[0] for k, v in _count_rows(counts).items()}})
        log.info("%s: %d points, %d voxels, naive %s", cloud_set, rows[-1]["n_points"], rows[-1]["n_voxels"],
                 counts.tolist())
    write_parquet(pd.DataFrame(rows), naive_output)


def stereo_graph_job(dataset_dir, keyframes_path, cloud_set, point_cloud, out):
    """The scan graph of one cloud set (points already global, for ``graph2tree -g``)."""
    from .octomap_io import write_graph

    write_graph(out, _cloud_set_scans(dataset_dir, keyframes_path, cloud_set, point_cloud))


def graph2tree_job(graph, out_ot, out_bt, mapping, log_path=None):
    """graph2tree with OctoMap's defaults; keeps its .ot and .bt."""
    from .mapping import run_graph2tree

    d = mapping["defaults"]
    run_graph2tree(graph, out_ot, bt_path=out_bt, resolution=mapping["resolution"], max_range=mapping["max_range"],
                   p_miss=d["p_miss"], p_hit=d["p_hit"], p_min=d["p_min"], p_max=d["p_max"], global_coords=True,
                   log=log_path)


def verify_job(graph, trace_path, settings, mapping, out, workdir):
    """graph2tree against the replay engine on sampled settings; fails if any voxel differs."""
    from .mapping import verify_against_graph2tree
    from .replay import load_trace

    tr = load_trace(trace_path)
    report = verify_against_graph2tree(graph, tr, settings, workdir)
    with atomic_open(out) as f:
        json.dump(report, f, indent=1, sort_keys=True, default=float)
        f.write("\n")


def _replay(tr, probabilities):
    """Log-odds float32 (V, S) of a trace for ``probabilities`` (S, 4): columns p_max, p_hit, p_miss, p_min."""
    from .replay import replay

    s = np.asarray(probabilities, dtype=np.float64).reshape(-1, 4)
    return replay(tr, p_hit=s[:, 1], p_miss=s[:, 2], p_min=s[:, 3], p_max=s[:, 0])


def reduction_job(dataset_dir, trace_inputs, spec, out, dataset_name):
    """The reduction rows of one matcher setting's cloud sets: its share of the data set's N_t pairs."""
    from .classify import Classifier
    from .dataset import load_dataset
    from .groundtruth import ground_truth_occupied_keys
    from .replay import load_trace

    info = load_dataset(dataset_dir)
    grid = P.point_cloud_grid(spec["point_cloud_grid"])
    all_cloud_sets = [P.cloud_set_id(c) for c in P.cloud_sets(grid)]
    settings = P.reduction_settings(spec["mapping_grid"])
    pairs = P.reduction_pairs(len(all_cloud_sets), len(settings), spec["n_datasets"], spec["dataset_index"],
                              spec["seed"])
    traces = trace_paths_by_cloud_set(trace_inputs)
    truth = ground_truth_occupied_keys(info, spec["resolution"])
    frames = []
    for cs_index in np.unique(pairs[:, 0]):
        cloud_set = all_cloud_sets[cs_index]
        if cloud_set not in traces:
            continue  # another matcher's cloud set
        chosen = settings[pairs[pairs[:, 0] == cs_index, 1]]
        tr = load_trace(traces[cloud_set])
        probs, inverse = np.unique(chosen[:, :4], axis=0, return_inverse=True)
        values = _replay(tr, probs)
        counts = Classifier(tr.keys, info, spec["resolution"], occupied_keys=truth).counts_from_log_odds(
            values[:, inverse.reshape(-1)], chosen[:, 4])
        cloud_params = P.parse_cloud_set_id(cloud_set)
        frame = pd.DataFrame({"dataset": dataset_name, "cloud_set": cloud_set,
                              **{p: cloud_params[p] for p in POINT_CLOUD_PARAMETERS},
                              **{p: chosen[:, i] for i, p in enumerate(OCTOMAP_PARAMETERS)},
                              **_count_rows(counts)})
        frames.append(frame)
    columns = ["dataset", "cloud_set", *POINT_CLOUD_PARAMETERS, *OCTOMAP_PARAMETERS, *COUNT_COLUMNS, "TPR", "FDR"]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)
    write_parquet(df[columns], out)
    log.info("%d pairs classified", len(df))


def tables_job(reduction_inputs, naive_inputs, out_reduction, out_naive):
    """Concatenate a data set's per-matcher tables; rank its cloud sets by naive-map FDR."""
    from .analysis import rank_cloud_sets

    reduction = pd.concat([pd.read_parquet(p) for p in reduction_inputs], ignore_index=True)
    reduction = reduction.sort_values(["cloud_set", *OCTOMAP_PARAMETERS], kind="stable")
    write_parquet(reduction, out_reduction)
    naive = pd.concat([pd.read_parquet(p) for p in naive_inputs], ignore_index=True)
    write_parquet(rank_cloud_sets(naive).sort_values("rank", kind="stable"), out_naive)


def nca_job(dataset_dir, reduction_path, nca_config, out):
    """NCA weights of the varying parameters for TPR and for FDR (rows with NaN metric are left out)."""
    from .dataset import load_dataset
    from .nca import NCAFeatureSelection

    info = load_dataset(dataset_dir)
    table = pd.read_parquet(reduction_path)
    rows = []
    for metric in ("TPR", "FDR"):
        defined = table[table[metric].notna()]
        # constant parameters are excluded, as in the paper
        parameters = [p for p in (*POINT_CLOUD_PARAMETERS, *OCTOMAP_PARAMETERS) if defined[p].astype(float).nunique() > 1]
        if len(defined) < 2 or not parameters:
            log.warning("%s: %d rows with a defined %s and %d varying parameters; no NCA fit", info.name,
                        len(defined), metric, len(parameters))
            continue
        try:
            model = NCAFeatureSelection(**nca_config).fit(defined[parameters].astype(float).to_numpy(),
                                                          defined[metric].to_numpy(float))
        except ValueError as exc:
            raise InputError(f"{reduction_path}: NCA fit for {metric} failed: {exc}") from None
        w = model.feature_weights_
        for name, weight in zip(parameters, w):
            rows.append({"dataset": info.name, "environment": info.environment, "texture": info.texture,
                         "metric": metric, "parameter": name, "weight": float(weight),
                         "normalised_weight": float(weight / w.max()) if w.max() > 0 else np.nan})
        log.info("%s %s: %s", info.name, metric, dict(zip(parameters, np.round(w, 4).tolist())))
    write_parquet(pd.DataFrame(rows, columns=["dataset", "environment", "texture", "metric", "parameter", "weight",
                                              "normalised_weight"]), out)


def _auc_of_settings(tr, classifier, probabilities, points):
    """TPR-FDR AUC (S,) of each setting (S, 4) with its ``points`` thresholds from p_min to p_max."""
    from .auc import tpr_fdr_auc_many
    from .classify import rates

    values = _replay(tr, probabilities)                          # (V, S)
    thresholds = np.stack([P.optimisation_thresholds(s[3], s[0], points) for s in probabilities])  # (S, T)
    tpr, fdr = rates(classifier.counts_from_log_odds(values, thresholds))  # counts (S, T, 4)
    return tpr_fdr_auc_many(fdr, tpr)


def _selected(naive_path, ranks):
    from .analysis import select_cloud_sets

    return select_cloud_sets(pd.read_parquet(naive_path), ranks)


def _auc_table(dataset_dir, naive_path, trace_inputs, ranks, probabilities, labels, points, resolution):
    """AUC of every (selected cloud set, setting): rows with the setting's label columns."""
    from .classify import Classifier
    from .dataset import load_dataset
    from .groundtruth import ground_truth_occupied_keys
    from .replay import load_trace

    info = load_dataset(dataset_dir)
    traces = trace_paths_by_cloud_set(trace_inputs)
    truth = ground_truth_occupied_keys(info, resolution)
    frames = []
    for _, row in _selected(naive_path, ranks).iterrows():
        tr = load_trace(traces[row["cloud_set"]])
        classifier = Classifier(tr.keys, info, resolution, occupied_keys=truth)
        auc = _auc_of_settings(tr, classifier, probabilities, points)
        frame = pd.DataFrame({"dataset": info.name, "environment": info.environment, "texture": info.texture,
                              "layout": info.layout, "rank": int(row["rank"]), "cloud_set": row["cloud_set"],
                              **{k: probabilities[:, i] for i, k in enumerate(P.MAPPING_GRID_KEYS)},
                              "auc": auc, **labels})
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def _default_probabilities(defaults):
    return np.array([[defaults[k] for k in P.MAPPING_GRID_KEYS]], dtype=np.float64)


def optimise_job(dataset_dir, naive_path, trace_inputs, ranks, grid, defaults, resolution, out):
    """AUC of the optimisation grid and of OctoMap's defaults on the selected cloud sets."""
    grid_settings = P.octomap_settings(grid)
    probabilities = np.vstack([grid_settings, _default_probabilities(defaults)])
    is_default = np.zeros(len(probabilities), dtype=bool)
    is_default[-1] = True
    df = _auc_table(dataset_dir, naive_path, trace_inputs, ranks, probabilities, {"is_default": is_default},
                    grid["p_t_points"], resolution)
    write_parquet(df, out)


def validate_job(dataset_dir, naive_path, trace_inputs, training_inputs, ranks, grid, defaults, resolution, out):
    """The training optimum's most frequent values against the defaults on a test data set."""
    from .analysis import best_settings, most_frequent_optimum

    best = best_settings(pd.concat([pd.read_parquet(p) for p in training_inputs], ignore_index=True))
    optimum = most_frequent_optimum(best)
    probabilities = np.vstack([_default_probabilities(defaults),
                               np.array([[optimum[k] for k in P.MAPPING_GRID_KEYS]], dtype=np.float64)])
    df = _auc_table(dataset_dir, naive_path, trace_inputs, ranks, probabilities,
                    {"setting": np.array(["default", "optimised"])}, grid["p_t_points"], resolution)
    write_parquet(df, out)


def split_job(train, test, out):
    df = pd.DataFrame({"dataset": [*train, *test], "group": ["train"] * len(train) + ["test"] * len(test)})
    with atomic_open(out) as f:
        df.sort_values("dataset").to_csv(f, index=False, lineterminator="\n")


def _write_csv(df, path):
    with atomic_open(path) as f:
        df.to_csv(f, index=False, lineterminator="\n", float_format="%.10g")


def summary_job(inputs, outputs, run_info):
    """Figures 5-8, the CSV tables and summary.md from the per-data-set results."""
    from . import analysis as A
    from . import figures
    from .summary import write_summary

    weights = pd.concat([pd.read_parquet(p) for p in inputs.nca], ignore_index=True)
    opt = pd.concat([pd.read_parquet(p) for p in inputs.optimisation], ignore_index=True)
    validation = pd.concat([pd.read_parquet(p) for p in inputs.validation], ignore_index=True)
    naive = pd.concat([pd.read_parquet(p) for p in inputs.naive], ignore_index=True)
    verification = [json.loads(Path(p).read_text()) for p in inputs.verify]

    weights_summary = A.weights_summary(weights)
    best = A.best_settings(opt)
    frequency = A.optimum_frequency(best)
    optimum = A.most_frequent_optimum(best)
    improvement = A.validation_improvement(validation)
    figures.figure5(weights, outputs.fig5)
    figures.figure6(best, outputs.fig6)
    figures.figure7(frequency, outputs.fig7)
    figures.figure8(improvement, outputs.fig8)
    tables = {"nca_weights": weights, "nca_weights_summary": weights_summary, "optimisation_auc": opt,
              "optimisation_best": best, "optimum_frequency": frequency, "validation_auc": validation,
              "validation_improvement": improvement, "naive_ranking": naive,
              # timings stay in the JSON records: tables depend on the config and seeds only
              "verification": pd.DataFrame([{k: v for k, v in r.items()
                                             if not isinstance(v, (list, dict)) and not k.endswith("_seconds")}
                                            for r in verification])}
    for name, df in tables.items():
        _write_csv(df, getattr(outputs, name))
    info = dict(run_info, verification=verification)
    write_summary(outputs.summary, weights_summary, best, frequency, optimum, improvement, info)


# ----------------------------------------------------------------------------------------------- pictures
VOXEL_CLASS_COLOURS = {"TP": "#2ca02c", "FP": "#d62728", "FN": "#ff7f0e"}


def voxel_classes(classifier, keys, occupied):
    """Per-voxel class of one map with ``keys`` (V, 3) uint16, as a (V,) str array: 'TP', 'FP', 'TN', 'FN' or '' (unknown in the truth).

    The same greedy association as :meth:`Classifier.counts`, voxel by voxel, for pictures.
    """
    from .groundtruth import FREE, OCCUPIED, pack_keys

    labels = classifier.labels_
    out = np.full(len(labels), "", dtype="<U2")
    out[(~occupied) & (labels == FREE)] = "TN"
    out[(~occupied) & (labels == OCCUPIED)] = "FN"
    taken = np.zeros(len(classifier.occupied_keys_), dtype=bool)
    indptr, ids = classifier.candidate_indptr_, classifier.candidate_ids_
    order = np.argsort(pack_keys(keys), kind="stable")
    for v in order:
        if not occupied[v] or labels[v] not in (FREE, OCCUPIED):
            continue
        out[v] = "FP"
        for g in ids[indptr[v]:indptr[v + 1]]:
            if not taken[g]:
                taken[g] = True
                out[v] = "TP"
                break
    return out


def _ground_frame(info):
    """A function mapping world points (N, 3) to a frame on the ground: horizontal axes centred under the
    boxes, third axis the height above the ground plane (m)."""
    up = np.asarray(info.ground.normal, dtype=np.float64)
    u = np.array([1.0, 0.0, 0.0]) - up[0] * up
    u /= np.linalg.norm(u)
    v = np.cross(up, u)
    centre = np.mean([b.center for b in info.boxes], axis=0)

    def to_scene(points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - centre
        return np.stack([p @ u, p @ v, np.asarray(points, np.float64).reshape(-1, 3) @ up + info.ground.offset],
                        axis=1)

    return to_scene


def _save_figure(figure, path):
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png", dpi=100, metadata={"Software": None})


def pictures_job(inputs, outputs, point_cloud, mapping):
    """A stereo pair, its disparity, a cloud set and the default vs optimised map of one data set."""
    import cv2
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .analysis import best_settings
    from .classify import Classifier
    from .dataset import load_dataset
    from .logodds import logodds
    from .replay import load_trace
    from .stereo import load_pair, sgbm

    info = load_dataset(inputs.dataset)
    pairs, _, _ = _keyframe_inputs(inputs.dataset, inputs.keyframes)
    opt = pd.read_parquet(inputs.optimisation)
    best = best_settings(opt)
    top = best.sort_values("rank", kind="stable").iloc[0]
    cloud_set = P.parse_cloud_set_id(top["cloud_set"])
    k = len(pairs) // 2
    left, right = load_pair(*pairs[k])

    fig = Figure(figsize=(10, 3.0), layout="constrained")
    FigureCanvasAgg(fig)
    for ax, img, title in zip(fig.subplots(1, 2), (left, right), ("left", "right")):
        ax.imshow(cv2.cvtColor(img, cv2.COLOR_BGR2RGB) if img.ndim == 3 else img, cmap="gray")
        ax.set_title(f"{info.name}, keyframe {k}: {title}")
        ax.axis("off")
    _save_figure(fig, outputs.pair)

    disparity = sgbm(left, right, cloud_set, colour=point_cloud["colour"]).astype(np.float32) / 16
    disparity[disparity < cloud_set["min_disparity"]] = np.nan
    fig = Figure(figsize=(6, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    im = ax.imshow(disparity, cmap="turbo")
    fig.colorbar(im, ax=ax, label="disparity (px); blank = invalid")
    ax.set_title(f"StereoSGBM {top['cloud_set']}")
    ax.axis("off")
    _save_figure(fig, outputs.disparity)

    scans = _cloud_set_scans(inputs.dataset, inputs.keyframes, cloud_set, point_cloud)
    points = np.concatenate([pts for _, pts in scans]) if scans else np.zeros((0, 3), np.float32)
    origins = np.array([o for o, _ in scans])
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    to_scene = _ground_frame(info)
    cloud, path = to_scene(points), to_scene(origins)
    near = np.hypot(cloud[:, 0], cloud[:, 1]) < 4.5
    ax.scatter(*cloud[near].T, c=cloud[near, 2], s=0.4, cmap="viridis", vmin=-0.1, vmax=1.0)
    ax.plot(*path.T, "r.-", lw=0.8, ms=4, label="keyframe origins")
    ax.set_xlabel("m")
    ax.set_ylabel("m")
    ax.set_zlabel("height above ground (m)")
    ax.set_title(f"cloud set {top['cloud_set']}\n(naive-map rank {int(top['rank'])}), "
                 f"{len(points)} points, those within 4.5 m of the boxes shown", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    _save_figure(fig, outputs.cloud)

    tr = load_trace(dict(trace_paths_by_cloud_set(inputs.traces))[top["cloud_set"]])
    classifier = Classifier(tr.keys, info, mapping["resolution"])
    d = mapping["defaults"]
    settings = {"OctoMap defaults": ([d["p_max"], d["p_hit"], d["p_miss"], d["p_min"]], d["p_t"])}
    optimum = [float(top[k]) for k in P.MAPPING_GRID_KEYS]
    settings["optimised"] = (optimum, float(P.optimisation_thresholds(optimum[3], optimum[0])[4]))
    fig = Figure(figsize=(11, 5), layout="constrained")
    FigureCanvasAgg(fig)
    centres = to_scene((tr.keys.astype(np.float64) - 32768 + 0.5) * mapping["resolution"])
    for i, (title, (probs, p_t)) in enumerate(settings.items()):
        values = _replay(tr, np.array([probs]))[:, 0]
        classes = voxel_classes(classifier, tr.keys, values >= logodds(p_t))
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        near = np.hypot(centres[:, 0], centres[:, 1]) < 2.0
        for name, colour in VOXEL_CLASS_COLOURS.items():
            sel = (classes == name) & near
            ax.scatter(*centres[sel].T, c=colour, s=6, marker="s",
                       label=f"{name} ({int((classes == name).sum())})", depthshade=False)
        ax.set_zlabel("height above ground (m)")
        ax.set_title(f"{title}: p_max {probs[0]:.3g}, p_hit {probs[1]:.3g}, p_miss {probs[2]:.3g}, "
                     f"p_min {probs[3]:.3g}, p_t {p_t:.3g}", fontsize=8)
        ax.legend(loc="upper left", fontsize=8)
    _save_figure(fig, outputs.maps)
