"""A client of lidarcast-server (lidarcast.v1): unary calls and a stream per sensor."""
import dataclasses
import queue
import threading
import time

import grpc
import numpy as np

from . import geometry
from .v1 import lidarcast_pb2 as pb
from .v1 import lidarcast_pb2_grpc as pb_grpc

GAP_POLICIES = {"rewarm": pb.GAP_POLICY_REWARM, "fill": pb.GAP_POLICY_FILL}
ENCODINGS = {"range": pb.PREDICTION_ENCODING_RANGE_IMAGE_U16,
             "points": pb.PREDICTION_ENCODING_POINTS_F32}
_HEALTH_NAMES = {0: "UNKNOWN", 1: "SERVING", 2: "NOT_SERVING", 3: "SERVICE_UNKNOWN"}


class LidarcastError(Exception):
    """A call the server (or gRPC) refused: code is a grpc.StatusCode, message the server's."""

    def __init__(self, code, message, sequence=None):
        where = f" (scan {sequence})" if sequence is not None else ""
        super().__init__(f"{code.name}{where}: {message}")
        self.code = code
        self.message = message
        self.sequence = sequence


def _varint(n):
    out = bytearray()
    while True:
        out.append((n & 0x7F) | (0x80 if n > 0x7F else 0))
        n >>= 7
        if not n:
            return bytes(out)


def _health_request(service):
    name = service.encode()
    return b"\n" + _varint(len(name)) + name if name else b""


def _raise_from(error):
    if isinstance(error, grpc.RpcError) and hasattr(error, "code"):
        raise LidarcastError(error.code(), error.details() or "") from None
    raise error


@dataclasses.dataclass
class TlsConfig:
    """PEM files: the CA that signed the server, and for mTLS the client's certificate and key;
    server_name overrides the name checked against the server's certificate."""
    ca: str
    cert: str = None
    key: str = None
    server_name: str = None


@dataclasses.dataclass
class ModelInfo:
    sensor: geometry.SensorGeometry
    past_frames: int
    future_frames: int
    period_us: int
    predictors: list
    proto: object  # the whole lidarcast.v1.ModelInfo
    # A model repository's versions: dicts of name, version, state ("READY", "LOADING",
    # "UNLOADING", "FAILED"), reason, is_default.
    versions: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Prediction:
    """The answer to one scan: frames[k] holds the (N, 3) float32 points predicted k + 1 scan
    periods ahead, at timestamps_us[k]; ranges[k] the (H, W) range image when the answer came as
    one (-1 where no point)."""
    sensor_id: str
    sequence: int
    timestamp_us: int
    predictor: str
    frames: list
    timestamps_us: list
    ranges: list
    filled_inputs: int
    proto: object
    model: str = ""        # the network's model and version that computed it
    model_version: int = 0
    # How the answered scan differs from the model's sensor, as (reason, message) pairs: the
    # server's warning that this answer may be wrong. Empty when the scan fits.
    sensor_mismatch: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class WarmingUp:
    """A scan accepted before the session holds a full window."""
    sequence: int
    scans_needed: int
    missing_scans: int
    gap: str


def _pose_message(pose):
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape == (4, 4):
        pose = pose[:3]
    if pose.shape != (3, 4):
        raise ValueError(f"a pose is a 4 x 4 (or 3 x 4) matrix, got shape {pose.shape}")
    return pb.Pose(matrix=pose.reshape(-1).tolist())


def make_scan(sensor_id, sequence, points, pose=None, timestamp_us=None):
    """A lidarcast.v1.Scan: points (N, 3) or (N, 4) float32 (x, y, z[, intensity]) in metres in the
    sensor frame, pose the sensor's 4 x 4 pose in a fixed world frame, timestamp_us microseconds."""
    data, with_intensity = geometry.encode_points(points)
    scan = pb.Scan(sensor_id=sensor_id, sequence=int(sequence), data=data,
                   encoding=pb.SCAN_ENCODING_POINTS_XYZI_F32 if with_intensity
                   else pb.SCAN_ENCODING_POINTS_XYZ_F32)
    if timestamp_us is not None:
        scan.timestamp_us = int(timestamp_us)
    if pose is not None:
        scan.pose.CopyFrom(_pose_message(pose))
    return scan


class Client:
    """Client("host:50051", token=None, tls=None): plaintext, or TLS / mTLS with a TlsConfig;
    token is sent as `authorization: Bearer TOKEN`."""

    def __init__(self, target, token=None, tls=None, timeout_s=60.0, max_message_bytes=64 << 20):
        options = [("grpc.max_receive_message_length", max_message_bytes),
                   ("grpc.max_send_message_length", max_message_bytes)]
        if tls is not None:
            read = lambda path: open(path, "rb").read() if path else None  # noqa: E731
            credentials = grpc.ssl_channel_credentials(read(tls.ca), read(tls.key), read(tls.cert))
            if tls.server_name:
                options.append(("grpc.ssl_target_name_override", tls.server_name))
            self._channel = grpc.secure_channel(target, credentials, options)
        else:
            self._channel = grpc.insecure_channel(target, options)
        self._stub = pb_grpc.LidarCastStub(self._channel)
        self._metadata = (("authorization", f"Bearer {token}"),) if token else ()
        self._timeout_s = timeout_s
        self._model = None
        self._directions = None

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request):
        try:
            return method(request, timeout=self._timeout_s, metadata=self._metadata)
        except grpc.RpcError as e:
            _raise_from(e)

    def health(self, service=""):
        """The gRPC health service's answer: "SERVING", "NOT_SERVING", ..."""
        # grpc.health.v1 has two one-field messages; written by hand, as Debian's grpcio has no
        # health stubs: HealthCheckRequest {string service = 1}, HealthCheckResponse {enum status
        # = 1}.
        check = self._channel.unary_unary("/grpc.health.v1.Health/Check",
                                          request_serializer=_health_request,
                                          response_deserializer=lambda data: data)
        data = self._call(check, service)
        status = data[1] if len(data) >= 2 and data[0] == 0x08 else 0  # field 1, varint
        return _HEALTH_NAMES.get(status, str(status))

    def model_info(self):
        info = self._call(self._stub.GetModelInfo, pb.GetModelInfoRequest())
        versions = [{"name": v.name, "version": v.version,
                     "state": pb.ModelVersionState.Name(v.state).replace("MODEL_VERSION_", ""),
                     "reason": v.reason, "is_default": v.is_default} for v in info.versions]
        self._model = ModelInfo(geometry.SensorGeometry.from_proto(info.sensor), info.past_frames,
                                info.future_frames, info.period_us, list(info.predictors), info,
                                versions)
        self._directions = None
        return self._model

    def _geometry(self):
        if self._model is None:
            self.model_info()
        if self._directions is None:
            self._directions = self._model.sensor.pixel_directions()
        return self._model.sensor, self._directions

    def decode(self, prediction):
        """A lidarcast.v1.Prediction as a Prediction: range images re-projected with the sensor
        geometry ModelInfo gives (as the C++ client's PredictionClouds)."""
        frames, ranges, stamps = [], [], []
        for frame in prediction.frames:
            stamps.append(frame.timestamp_us)
            if prediction.encoding == pb.PREDICTION_ENCODING_RANGE_IMAGE_U16:
                sensor, directions = self._geometry()
                image = geometry.decode_range_image(frame.data, sensor)
                ranges.append(image)
                frames.append(geometry.reproject(image, directions))
            else:
                frames.append(geometry.decode_points(frame.data))
        return Prediction(prediction.sensor_id, prediction.sequence, prediction.timestamp_us,
                          prediction.predictor, frames, stamps, ranges, prediction.filled_inputs,
                          prediction, prediction.model, prediction.model_version,
                          [(m.reason, m.message) for m in prediction.sensor_mismatch])

    @staticmethod
    def _options(predictor, encoding, gap_policy, period_us=None, model=None, model_version=0,
                 sensor=None):
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding is one of {sorted(ENCODINGS)}, not {encoding!r}")
        if gap_policy not in GAP_POLICIES:
            raise ValueError(f"gap_policy is one of {sorted(GAP_POLICIES)}, not {gap_policy!r}")
        options = pb.SessionOptions(predictor=predictor or "",
                                    prediction_encoding=ENCODINGS[encoding],
                                    gap_policy=GAP_POLICIES[gap_policy])
        if period_us:
            options.period_us = int(period_us)
        options.model = model or ""
        options.model_version = int(model_version)
        options.sensor = sensor or ""
        return options

    def predict(self, sensor_id, window, predictor="", encoding="range", model=None,
                model_version=0):
        """One prediction from a whole window: a list of (points, pose or None, timestamp_us or
        None), oldest first, of the model's past_frames scans. model, model_version: a model
        repository's version (0: the default)."""
        scans = [make_scan(sensor_id, i, points, pose, stamp)
                 for i, (points, pose, stamp) in enumerate(window)]
        request = pb.PredictRequest(scans=scans,
                                    options=self._options(predictor, encoding, "rewarm",
                                                          model=model,
                                                          model_version=model_version))
        return self.decode(self._call(self._stub.Predict, request).prediction)

    def predict_next(self, sensor_id, sequence, points, pose=None, timestamp_us=None,
                     predictor="", encoding="range", gap_policy="rewarm"):
        """One scan into the sensor's server-side session: a Prediction, or WarmingUp while the
        session fills its window."""
        request = pb.PredictNextRequest(
            scan=make_scan(sensor_id, sequence, points, pose, timestamp_us),
            options=self._options(predictor, encoding, gap_policy))
        response = self._call(self._stub.PredictNext, request)
        if response.HasField("warming_up"):
            w = response.warming_up
            return WarmingUp(w.sequence, w.scans_needed, w.missing_scans, w.gap)
        return self.decode(response.prediction)

    def close_session(self, sensor_id):
        """Closes the sensor's session; the number of scans it accepted."""
        return self._call(self._stub.CloseSession,
                          pb.CloseSessionRequest(sensor_id=sensor_id)).scans_accepted

    def stream(self, sensor_id, gap_policy="rewarm", predictor="", encoding="range",
               max_in_flight=4, period_us=None, model=None, model_version=0, sensor=None):
        """A SensorStream (a context manager): send() scans, answers() or predictions() back.
        model, model_version: a model repository's model and version (0: its default, followed
        to each new version at the next window); sensor: without model, the model for this
        sensor preset ("hdl64e", "os1-64"); neither: the server's default model."""
        return SensorStream(self, sensor_id,
                            self._options(predictor, encoding, gap_policy, period_us, model,
                                          model_version, sensor), max_in_flight)


_CLOSED = object()


class SensorStream:
    """One StreamPredict call for one sensor. send() blocks while max_in_flight scans wait for
    their answer, so a slow server slows the sender instead of growing memory. Answers come in
    the order of the scans: Prediction, WarmingUp, or LidarcastError for a scan the server
    refused. Leaving the `with` block ends the call (after the answers, unless an exception is
    leaving it, which cancels it)."""

    def __init__(self, client, sensor_id, options, max_in_flight):
        if max_in_flight < 1:
            raise ValueError("max_in_flight must be at least 1")
        self._client = client
        self._sensor_id = sensor_id
        self._options = options
        self._slots = threading.BoundedSemaphore(max_in_flight)
        self._requests = queue.Queue()
        self._answers = queue.Queue()
        self._sequence = 0
        self._sent = 0
        self._call = None
        self._reader = None
        self._error = None

    def __enter__(self):
        def requests():
            first = True
            while True:
                scan = self._requests.get()
                if scan is _CLOSED:
                    return
                request = pb.StreamPredictRequest(scan=scan)
                if first:
                    request.options.CopyFrom(self._options)
                    first = False
                yield request

        self._call = self._client._stub.StreamPredict(requests(),
                                                      metadata=self._client._metadata)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        return self

    def _read(self):
        try:
            for response in self._call:
                kind = response.WhichOneof("answer")
                if kind == "prediction":
                    answer = self._client.decode(response.prediction)
                elif kind == "warming_up":
                    w = response.warming_up
                    answer = WarmingUp(w.sequence, w.scans_needed, w.missing_scans, w.gap)
                else:
                    e = response.error
                    answer = LidarcastError(grpc.StatusCode(_status_code(e.code)), e.message,
                                            e.sequence)
                self._answers.put(answer)
                self._slots.release()
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.CANCELLED or self._error is None:
                self._error = LidarcastError(e.code(), e.details() or "")
        except Exception as e:  # a decoding error: ends the stream with it
            self._error = e
            self._call.cancel()
        finally:
            self._answers.put(_CLOSED)

    def send(self, points, pose=None, timestamp_us=None, sequence=None):
        """Sends one scan (sequence: the next one unless given); returns its sequence number."""
        if self._error is not None:
            raise self._error
        while not self._slots.acquire(timeout=0.1):
            if self._error is not None:
                raise self._error
        self._sequence = self._sequence + 1 if sequence is None else int(sequence)
        self._requests.put(make_scan(self._sensor_id, self._sequence, points, pose, timestamp_us))
        self._sent += 1
        return self._sequence

    def answers(self, timeout_s=None):
        """Answers as they come, until the stream ends (after close()) or timeout_s passes
        without one."""
        while True:
            try:
                answer = self._answers.get(timeout=timeout_s)
            except queue.Empty:
                return
            if answer is _CLOSED:
                if self._error is not None:
                    raise self._error
                return
            yield answer

    def receive(self, timeout_s=None):
        """The next answer (None if the stream ended or timeout_s passed)."""
        return next(self.answers(timeout_s), None)

    def predictions(self, timeout_s=None):
        """The predictions only; a refused scan raises its LidarcastError."""
        for answer in self.answers(timeout_s):
            if isinstance(answer, LidarcastError):
                raise answer
            if isinstance(answer, Prediction):
                yield answer

    def close(self):
        """No more scans: the server answers the ones sent, then the stream ends."""
        self._requests.put(_CLOSED)

    def cancel(self):
        self._error = self._error or LidarcastError(grpc.StatusCode.CANCELLED, "cancelled")
        if self._call is not None:
            self._call.cancel()

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.cancel()
        else:
            self.close()
        if self._reader is not None:
            self._reader.join(timeout=30)
        return False


def _status_code(value):
    for code in grpc.StatusCode:
        if code.value[0] == value:
            return code.value
    return grpc.StatusCode.UNKNOWN.value
