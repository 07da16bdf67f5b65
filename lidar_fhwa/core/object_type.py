"""Object type by PointNet (car / cyclist / pedestrian / other): what keeps non-vehicles out
of the vehicle stream.

"car" is every motor vehicle, FHWA Classes 1-14 (motorcycles and trucks too); "cyclist" is
a bicycle or a scooter with its rider; "other" is what is neither (animals, blown
vegetation, work-zone drums and barricades, a loose panel).

The network is PointNet (Qi et al., CVPR 2017) without its input T-Net: a roadside
cluster's ground is known (z up from the road), so only the yaw is free, and
:func:`canonical_cloud` fixes it by turning the cluster's top-view main axis onto x. A
shared per-point MLP, a max pool over the points, then a small fully connected head. Class
balancing: the cross-entropy weighs each class by the inverse of its share of the training
set, so a site's own labels (mostly cars) still teach the rare types. Stored as float16
safetensors with its settings and training recipe, read back without pickle.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.checks import check_ranges, is_whole
from lidar_fhwa.core.errors import ModelFileError

OBJECT_TYPES = ('car', 'cyclist', 'pedestrian', 'other')
VEHICLE_TYPE = 'car'
FORMAT = 'lidar_fhwa.object_type_pointnet/1'


@dataclass(frozen=True)
class PointNetConfig:
    """The network and its training.

    Attributes:
        points: Points per cloud fed to the network (drawn with replacement from smaller
            clusters; a max pool does not count duplicates).
        point_layers: Widths of the shared per-point MLP.
        head_layers: Widths of the fully connected head.
        dropout: Dropout after each head layer.
        epochs: Passes over the training set (new point draws and flips each pass).
        batch_size: Clouds per step.
        learning_rate: Adam's step size.
        weight_decay: Adam's L2 penalty.

    """

    points: int = 256
    point_layers: tuple[int, ...] = (64, 128, 256)
    head_layers: tuple[int, ...] = (128, 64)
    dropout: float = 0.3
    epochs: int = 30
    batch_size: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {
            'points': is_whole(self.points) and self.points >= 8,
            'point_layers': bool(self.point_layers) and all(
                is_whole(w) and w >= 1 for w in self.point_layers),
            'head_layers': all(is_whole(w) and w >= 1 for w in self.head_layers),
            'dropout': 0 <= self.dropout < 1,
            'epochs': is_whole(self.epochs) and self.epochs >= 1,
            'batch_size': is_whole(self.batch_size) and self.batch_size >= 2,
            'learning_rate': self.learning_rate > 0,
            'weight_decay': self.weight_decay >= 0,
        })


def canonical_cloud(xyz: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """(N, 3) points centred on their top-view centroid and turned so that their top-view
    main axis is x; z stays height above the road, since size tells a truck from a bush.

    Raises:
        ValueError: If there are no finite points.

    """
    points = np.asarray(xyz, np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if points.shape[0] == 0:
        msg = 'an object needs at least one finite point'
        raise ValueError(msg)
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    if points.shape[0] > 1:
        _, vectors = np.linalg.eigh(np.cov(xy.T))
        main = vectors[:, -1]
    else:
        main = np.array([1.0, 0.0])
    along, across = xy @ main, xy @ np.array([-main[1], main[0]])
    return np.column_stack([along, across, points[:, 2]]).astype(np.float32)


def _draw(cloud: npt.NDArray[np.float32], n: int, rng: np.random.Generator,
          *, flip: bool) -> npt.NDArray[np.float32]:
    index = rng.choice(cloud.shape[0], n, replace=cloud.shape[0] < n)
    drawn = cloud[index]
    if flip:  # the main axis has no sign: both ways along it and across it are the same
        drawn = drawn * np.array([rng.choice([-1, 1]), rng.choice([-1, 1]), 1], np.float32)
    return drawn


def _network(config: PointNetConfig, outputs: int):  # noqa: ANN202 (torch)
    import torch  # noqa: PLC0415 (seconds to import: only where a network is built)

    class PointNet(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            layers: list[torch.nn.Module] = []
            width = 3
            for w in config.point_layers:
                layers += [torch.nn.Conv1d(width, w, 1), torch.nn.BatchNorm1d(w),
                           torch.nn.ReLU()]
                width = w
            self.per_point = torch.nn.Sequential(*layers)
            head: list[torch.nn.Module] = []
            for w in config.head_layers:
                head += [torch.nn.Linear(width, w), torch.nn.BatchNorm1d(w), torch.nn.ReLU(),
                         torch.nn.Dropout(config.dropout)]
                width = w
            head.append(torch.nn.Linear(width, outputs))
            self.head = torch.nn.Sequential(*head)

        def forward(self, clouds: torch.Tensor) -> torch.Tensor:  # (B, points, 3)
            features = self.per_point(clouds.transpose(1, 2)).max(dim=2).values
            return self.head(features)

    return PointNet()


class ObjectTypeClassifier:
    """A trained PointNet and the types it scores."""

    def __init__(self, network, config: PointNetConfig, recipe: dict) -> None:  # noqa: ANN001
        self.network = network.eval()
        self.config = config
        self.recipe = recipe

    def scores(self, clouds: Sequence[npt.ArrayLike]) -> npt.NDArray[np.float64]:
        """(M, 4) softmax scores over :data:`OBJECT_TYPES`, one row per cloud; the same
        clouds always give the same scores (the point draw is seeded).

        Raises:
            ValueError: If a cloud has no finite point.

        """
        import torch  # noqa: PLC0415

        if not clouds:
            return np.zeros((0, len(OBJECT_TYPES)))
        rng = np.random.default_rng(0)
        batch = np.stack([_draw(canonical_cloud(c), self.config.points, rng, flip=False)
                          for c in clouds])
        with torch.no_grad():
            logits = self.network(torch.from_numpy(batch))
        return torch.softmax(logits, dim=1).double().numpy()

    def save(self, path: str | Path) -> None:
        """float16 safetensors (BatchNorm's step counter stays an integer)."""
        from safetensors.torch import save_file  # noqa: PLC0415
        import torch  # noqa: PLC0415

        tensors = {name: (value.to(torch.float16) if value.is_floating_point() else value)
                   .detach().contiguous()
                   for name, value in self.network.state_dict().items()}
        metadata = {'format': FORMAT, 'types': json.dumps(list(OBJECT_TYPES)),
                    'config': json.dumps(asdict(self.config)),
                    'recipe': json.dumps(self.recipe)}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_file(tensors, str(path), metadata=metadata)

    @classmethod
    def load(cls, path: str | Path) -> ObjectTypeClassifier:
        """Read a file `save` wrote (no pickle: safetensors holds only tensors and text).

        Raises:
            ModelFileError: If it cannot be read or is not an object-type PointNet of ours.

        """
        from safetensors import SafetensorError  # noqa: PLC0415
        from safetensors.torch import load_file, safe_open  # noqa: PLC0415
        import torch  # noqa: PLC0415

        try:
            with safe_open(str(path), framework='pt') as handle:
                metadata = handle.metadata() or {}
            tensors = load_file(str(path))
        except (OSError, SafetensorError) as error:
            msg = f'cannot read the object-type model {path}: {error}'
            raise ModelFileError(msg) from error
        if (metadata.get('format') != FORMAT
                or json.loads(metadata.get('types', '[]')) != list(OBJECT_TYPES)):
            msg = (f'{path} is not a {FORMAT} model of the types {OBJECT_TYPES} (format '
                   f'{metadata.get("format")!r})')
            raise ModelFileError(msg)
        settings = json.loads(metadata['config'])
        config = PointNetConfig(**{k: tuple(v) if isinstance(v, list) else v
                                   for k, v in settings.items()})
        network = _network(config, len(OBJECT_TYPES))
        try:
            network.load_state_dict({name: value.to(torch.float32)
                                     if value.is_floating_point() else value
                                     for name, value in tensors.items()})
        except RuntimeError as error:
            msg = f'{path}: the weights do not fit the network its settings describe: {error}'
            raise ModelFileError(msg) from error
        return cls(network, config, json.loads(metadata['recipe']))


def class_weights(labels: npt.NDArray[np.int64], types: int) -> npt.NDArray[np.float32]:
    """Each type weighed by the inverse of its share; a type absent from the labels gets 0."""
    counts = np.bincount(labels, minlength=types).astype(np.float64)
    present = counts > 0
    weights = np.zeros(types)
    weights[present] = counts.sum() / (present.sum() * counts[present])
    return weights.astype(np.float32)


def train_object_type(clouds: Sequence[npt.ArrayLike], labels: Sequence[str], *,
                      config: PointNetConfig = PointNetConfig(), seed: int = 0,  # noqa: B008
                      recipe: dict | None = None,
                      progress: Callable[[int, float], None] | None = None,
                      ) -> ObjectTypeClassifier:
    """Train PointNet on labelled clusters, deterministically for a seed.

    Args:
        clouds: (N_i, 3) road-frame points of each object.
        labels: Each one's type, one of :data:`OBJECT_TYPES`.
        config: Network and training settings.
        seed: Initial weights, point draws, flips, batches and dropout follow from it.
        recipe: How the training data was made, stored with the weights.
        progress: Called after each epoch with its index and mean loss.

    Raises:
        ValueError: If the labels are not object types or do not match the clouds.

    """
    import torch  # noqa: PLC0415

    unknown = sorted(set(labels) - set(OBJECT_TYPES))
    if unknown or len(labels) != len(clouds) or len(set(labels)) < 2:
        msg = (f'training needs one label of {OBJECT_TYPES} per cloud and two types at '
               f'least; got {len(labels)} labels for {len(clouds)} clouds, unknown {unknown}')
        raise ValueError(msg)
    canonical = [canonical_cloud(c) for c in clouds]
    y = np.array([OBJECT_TYPES.index(label) for label in labels])
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    network = _network(config, len(OBJECT_TYPES))
    loss_of = torch.nn.CrossEntropyLoss(
        weight=torch.from_numpy(class_weights(y, len(OBJECT_TYPES))))
    optimiser = torch.optim.Adam(network.parameters(), lr=config.learning_rate,
                                 weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs)
    for epoch in range(config.epochs):
        network.train()
        order = rng.permutation(len(canonical))
        total = 0.0
        # A last batch of one would break BatchNorm: it joins the one before.
        starts = range(0, max(len(order) - 1, 1), config.batch_size)
        for start in starts:
            chosen = order[start:start + config.batch_size]
            if len(order) - (start + config.batch_size) == 1:
                chosen = order[start:]
            batch = np.stack([_draw(canonical[i], config.points, rng, flip=True)
                              for i in chosen])
            optimiser.zero_grad()
            loss = loss_of(network(torch.from_numpy(batch)), torch.from_numpy(y[chosen]))
            loss.backward()
            optimiser.step()
            total += loss.item() * len(chosen)
        schedule.step()
        if progress is not None:
            progress(epoch, total / len(canonical))
    return ObjectTypeClassifier(network, config, recipe or {})


@dataclass(frozen=True)
class ObjectTypeConfig:
    """How a finished track's type is decided.

    Attributes:
        frames: The track's densest frames that are scored; their mean score decides.
        min_non_vehicle_score: A track leaves the vehicle stream only when the network
            gives this much to the non-vehicle types together: dropping a vehicle loses a
            count a DOT pays for, keeping a cyclist costs one wrong record.
        max_non_vehicle_speed_mps: Faster than this, a track is a vehicle whatever the
            network says (a sprinting cyclist or a running deer stays under 12 m/s, 43 km/h;
            a motorcycle seen from afar may look like a bicycle).

    """

    frames: int = 5
    min_non_vehicle_score: float = 0.8
    max_non_vehicle_speed_mps: float = 12.0

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {'frames': is_whole(self.frames) and self.frames >= 1,
                            'min_non_vehicle_score': 0.5 <= self.min_non_vehicle_score <= 1,
                            'max_non_vehicle_speed_mps': self.max_non_vehicle_speed_mps >= 0})


@dataclass(frozen=True)
class ObjectType:
    """A track's type: the winner of the mean scores, and whether it is a vehicle."""

    object_type: str
    scores: dict[str, float]
    is_vehicle: bool


def track_object_type(classifier: ObjectTypeClassifier,
                      frames: Sequence[npt.ArrayLike], speed_mps: float,
                      config: ObjectTypeConfig = ObjectTypeConfig()) -> ObjectType:  # noqa: B008
    """Score a track's densest frames (its points in each, road frame) and decide, with its
    mean speed as a guard.

    Raises:
        ValueError: If there are no frames with a finite point.

    """
    clouds = [np.asarray(f, np.float64).reshape(-1, 3) for f in frames]
    clouds = [c for c in clouds if np.isfinite(c).all(axis=1).any()]
    if not clouds:
        msg = 'a track needs a frame with a finite point to be typed'
        raise ValueError(msg)
    densest = sorted(range(len(clouds)), key=lambda i: -clouds[i].shape[0])[:config.frames]
    mean = classifier.scores([clouds[i] for i in densest]).mean(axis=0)
    scores = {t: float(s) for t, s in zip(OBJECT_TYPES, mean, strict=True)}
    non_vehicle = 1.0 - scores[VEHICLE_TYPE]
    return ObjectType(OBJECT_TYPES[int(np.argmax(mean))], scores,
                      is_vehicle=(non_vehicle < config.min_non_vehicle_score
                                  or abs(speed_mps) > config.max_non_vehicle_speed_mps))
