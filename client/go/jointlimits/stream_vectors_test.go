package jointlimits_test

// The stream cases (tests/vectors/streams/*.json, format
// `jointlimits-stream-vectors/1`: subjects, timestamps, the speed rule)
// through the Go client: each on a server of its own started with the case's
// server_args, every batch in order on one Stream (one at a time: the speed
// rule's histories depend on the order), then the batches marked unary_same
// alone through Evaluate; the clamped outputs evaluated again without
// timestamps. The one checker (tests/reference/vector_check.py) judges the
// results; this runner holds no rule and no tolerance.

import (
	"encoding/json"
	"fmt"
	"os"
	"path/filepath"
	"sort"
	"strings"
	"testing"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

// streamBatch is one FrameBatch of a stream case.
type streamBatch struct {
	Seq        uint64 `json:"seq"`
	LimitSet   string `json:"limit_set"`
	Subject    string `json:"subject"`
	FrameCount uint32 `json:"frame_count"`
	JointCount int    `json:"joint_count"`
	Options    struct {
		Clamp        bool   `json:"clamp"`
		Projection   string `json:"projection"`
		ReportExcess bool   `json:"report_excess"`
	} `json:"options"`
	FrameTimeUs []int64  `json:"frame_time_us"` // nil: no timestamps
	Rotations   []number `json:"rotations"`
	UnarySame   bool     `json:"unary_same"`
}

type streamCase struct {
	name       string // "streams/<stem>"
	serverArgs []string
	sets       []*pb.LimitSet
	batches    []streamBatch
}

func loadStreamCase(path string) (*streamCase, error) {
	data, err := os.ReadFile(path)
	if err != nil {
		return nil, err
	}
	var f struct {
		Format     string            `json:"format"`
		ServerArgs []string          `json:"server_args"`
		LimitSets  []json.RawMessage `json:"limit_sets"`
		Batches    []streamBatch     `json:"batches"`
	}
	if err := json.Unmarshal(data, &f); err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	if f.Format != "jointlimits-stream-vectors/1" {
		return nil, fmt.Errorf("%s: unknown format %q", path, f.Format)
	}
	c := &streamCase{name: "streams/" + strings.TrimSuffix(filepath.Base(path), ".json"),
		serverArgs: f.ServerArgs, batches: f.Batches}
	for _, raw := range f.LimitSets {
		set, err := jointlimits.ParseLimitSetJSON(raw)
		if err != nil {
			return nil, fmt.Errorf("%s: %w", path, err)
		}
		c.sets = append(c.sets, set)
	}
	for _, b := range c.batches {
		if len(b.Rotations) != 4*int(b.FrameCount)*b.JointCount {
			return nil, fmt.Errorf("%s: batch %d: lengths do not match %d frames x %d joints",
				path, b.Seq, b.FrameCount, b.JointCount)
		}
		if _, ok := pb.Projection_value[b.Options.Projection]; !ok {
			return nil, fmt.Errorf("%s: batch %d: unknown projection %q", path, b.Seq, b.Options.Projection)
		}
	}
	return c, nil
}

// frameBatch is b on the wire (a new message each time: Send may set seq).
func (b *streamBatch) frameBatch() *pb.FrameBatch {
	rotations := make([]float32, len(b.Rotations))
	for i, x := range b.Rotations {
		rotations[i] = float32(x)
	}
	batch := jointlimits.NewBatch(b.LimitSet, b.FrameCount, rotations, jointlimits.EvaluateOptions{
		Clamp: b.Options.Clamp, ReportExcess: b.Options.ReportExcess,
		Projection: pb.Projection(pb.Projection_value[b.Options.Projection]),
		Subject:    b.Subject, FrameTimeUs: b.FrameTimeUs})
	batch.Seq = b.Seq
	return batch
}

// batchResult is one batch's entry of a stream case's result: the fields got
// back, or the batch's rejection (then nothing else).
type batchResult struct {
	Seq             uint64      `json:"seq"`
	Error           *batchError `json:"error,omitempty"`
	Status          []int       `json:"status,omitempty"`
	ViolatingFrames *uint32     `json:"violating_frames,omitempty"`
	SwingExcessDeg  []number    `json:"swing_excess_deg,omitempty"`
	TwistExcessDeg  []number    `json:"twist_excess_deg,omitempty"`
	SpeedExcessDegS []number    `json:"speed_excess_deg_s,omitempty"`
	Rotations       []number    `json:"rotations,omitempty"`
	Again           *again      `json:"again,omitempty"`
}

type batchError struct {
	Code    int32  `json:"code"`
	Message string `json:"message"`
}

// streamResult is a stream case run one way ("Stream" or "Evaluate").
type streamResult struct {
	Vector  string        `json:"vector"`
	Via     string        `json:"via"`
	Batches []batchResult `json:"batches"`
}

func gotBatch(t *testing.T, c *jointlimits.Client, name string, b *streamBatch, r *pb.FrameResult, via string) batchResult {
	out := batchResult{Seq: r.GetSeq()}
	if e := r.GetError(); e != nil && e.GetCode() != 0 {
		out.Error = &batchError{Code: e.GetCode(), Message: e.GetMessage()}
		return out
	}
	frames := r.GetViolatingFrames()
	out.ViolatingFrames = &frames
	for _, s := range r.GetStatus() {
		out.Status = append(out.Status, int(s))
	}
	out.SwingExcessDeg = numbers(r.GetSwingExcessDeg())
	out.TwistExcessDeg = numbers(r.GetTwistExcessDeg())
	out.SpeedExcessDegS = numbers(r.GetSpeedExcessDegS())
	out.Rotations = numbers(r.GetRotations())
	if b.Options.Clamp && len(r.GetRotations()) > 0 {
		a, err := c.EvaluateRotations(ctxT(t), b.LimitSet, b.FrameCount, r.GetRotations(),
			jointlimits.EvaluateOptions{Projection: pb.Projection(pb.Projection_value[b.Options.Projection]),
				ReportExcess: true})
		if err != nil {
			t.Errorf("%s batch %d via %s: re-evaluating the clamped outputs: %v", name, b.Seq, via, err)
		} else {
			out.Again = &again{numbers(a.GetSwingExcessDeg()), numbers(a.GetTwistExcessDeg())}
		}
	}
	return out
}

// runStreamCase runs one case on a server of its own, both ways.
func runStreamCase(t *testing.T, sc *streamCase) []streamResult {
	s, err := launchWith(serverBin(t), t.TempDir(), false, sc.serverArgs)
	if err != nil {
		t.Fatal(err)
	}
	defer s.Stop()
	c := dial(t, s)
	for _, set := range sc.sets {
		if _, err := c.Put(ctxT(t), set, 0); err != nil {
			t.Fatal(err)
		}
	}
	streamed := streamResult{Vector: sc.name, Via: "Stream", Batches: []batchResult{}}
	st, err := c.OpenStream(ctxT(t), 1)
	if err != nil {
		t.Fatal(err)
	}
	for i := range sc.batches {
		b := &sc.batches[i]
		if _, err := st.Send(b.frameBatch()); err != nil {
			t.Fatalf("%s: batch %d: %v", sc.name, b.Seq, err)
		}
		r, err := st.Recv()
		if err != nil {
			t.Fatalf("%s: batch %d: %v", sc.name, b.Seq, err)
		}
		streamed.Batches = append(streamed.Batches, gotBatch(t, c, sc.name, b, r, "Stream"))
	}
	if err := st.Close(); err != nil {
		t.Errorf("%s: closing the stream: %v", sc.name, err)
	}
	unary := streamResult{Vector: sc.name, Via: "Evaluate", Batches: []batchResult{}}
	for i := range sc.batches {
		b := &sc.batches[i]
		if !b.UnarySame {
			continue
		}
		r, err := c.Evaluate(ctxT(t), b.frameBatch())
		if err != nil {
			t.Fatalf("%s: batch %d through Evaluate: %v", sc.name, b.Seq, err)
		}
		unary.Batches = append(unary.Batches, gotBatch(t, c, sc.name, b, r, "Evaluate"))
	}
	return []streamResult{streamed, unary}
}

func TestStreamVectors(t *testing.T) {
	files, err := filepath.Glob(filepath.Join(vectorDir(), "streams", "*.json"))
	if err != nil {
		t.Fatal(err)
	}
	sort.Strings(files)
	if len(files) < 5 {
		t.Fatalf("only %d stream cases in %s/streams: an empty or misplaced directory must not pass",
			len(files), vectorDir())
	}
	serverBin(t)
	var results []streamResult
	for _, file := range files {
		sc, err := loadStreamCase(file)
		if err != nil {
			t.Error(err)
			continue
		}
		t.Run(strings.TrimPrefix(sc.name, "streams/"), func(t *testing.T) {
			results = append(results, runStreamCase(t, sc)...)
		})
	}
	check(t, results)
}
