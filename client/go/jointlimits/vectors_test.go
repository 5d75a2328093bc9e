package jointlimits_test

// The conformance vectors (tests/vectors/*.json, format
// `jointlimits-vectors/1`) through the Go client against a real server: each
// vector's limit set is Put, its rotations evaluated with Evaluate and again
// through a Stream (batches of up to 7 frames, a window of 3), the clamped
// outputs evaluated again, and everything the client got written into one
// results file that the one checker (tests/reference/vector_check.py) judges
// by the rules and tolerances of the vector files. This runner holds no rule
// and no tolerance.

import (
	"bytes"
	"encoding/json"
	"fmt"
	"math"
	"os"
	"os/exec"
	"path/filepath"
	"sort"
	"strconv"
	"strings"
	"testing"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

// number is a float or double field of the protobuf JSON mapping: a JSON
// number or a string ("NaN", "Infinity", "-Infinity", or digits).
type number float64

func (n *number) UnmarshalJSON(b []byte) error {
	var s string
	if err := json.Unmarshal(b, &s); err == nil {
		switch s {
		case "NaN":
			*n = number(math.NaN())
		case "Infinity":
			*n = number(math.Inf(1))
		case "-Infinity":
			*n = number(math.Inf(-1))
		default:
			f, err := strconv.ParseFloat(s, 64)
			if err != nil {
				return err
			}
			*n = number(f)
		}
		return nil
	}
	var f float64
	if err := json.Unmarshal(b, &f); err != nil {
		return err
	}
	*n = number(f)
	return nil
}

func (n number) MarshalJSON() ([]byte, error) {
	f := float64(n)
	switch {
	case math.IsNaN(f):
		return []byte(`"NaN"`), nil
	case math.IsInf(f, 1):
		return []byte(`"Infinity"`), nil
	case math.IsInf(f, -1):
		return []byte(`"-Infinity"`), nil
	}
	return json.Marshal(f)
}

// vector is a vector file's input: its limit set and one batch.
type vector struct {
	name      string
	set       *pb.LimitSet
	frames    int
	rotations []float32
	opts      jointlimits.EvaluateOptions
}

func loadVector(path string) (*vector, error) {
	data, err := os.ReadFile(path)
	if err != nil {
		return nil, err
	}
	var f struct {
		Format     string          `json:"format"`
		LimitSet   json.RawMessage `json:"limit_set"`
		FrameCount int             `json:"frame_count"`
		JointCount int             `json:"joint_count"`
		Options    struct {
			Clamp        bool   `json:"clamp"`
			Projection   string `json:"projection"`
			ReportExcess bool   `json:"report_excess"`
		} `json:"options"`
		Rotations []number `json:"rotations"`
	}
	if err := json.Unmarshal(data, &f); err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	if f.Format != "jointlimits-vectors/1" {
		return nil, fmt.Errorf("%s: unknown format %q", path, f.Format)
	}
	v := &vector{name: strings.TrimSuffix(filepath.Base(path), ".json"), frames: f.FrameCount}
	// The limit set goes to the server as written: protobuf JSON.
	if v.set, err = jointlimits.ParseLimitSetJSON(f.LimitSet); err != nil {
		return nil, fmt.Errorf("%s: %w", path, err)
	}
	if len(v.set.GetJoints()) != f.JointCount || len(f.Rotations) != 4*f.FrameCount*f.JointCount {
		return nil, fmt.Errorf("%s: lengths do not match %d frames x %d joints", path, f.FrameCount, f.JointCount)
	}
	for _, x := range f.Rotations {
		v.rotations = append(v.rotations, float32(x))
	}
	proj, ok := pb.Projection_value[f.Options.Projection]
	if !ok {
		return nil, fmt.Errorf("%s: unknown projection %q", path, f.Options.Projection)
	}
	v.opts = jointlimits.EvaluateOptions{Clamp: f.Options.Clamp, ReportExcess: f.Options.ReportExcess,
		Projection: pb.Projection(proj)}
	return v, nil
}

func vectorDir() string { return filepath.Join(sourceDir(), "tests", "vectors") }

func vectorFiles(t *testing.T) []string {
	files, err := filepath.Glob(filepath.Join(vectorDir(), "*.json"))
	if err != nil {
		t.Fatal(err)
	}
	sort.Strings(files)
	return files
}

func numbers(fs []float32) []number {
	if len(fs) == 0 {
		return nil
	}
	out := make([]number, len(fs))
	for i, f := range fs {
		out[i] = number(f)
	}
	return out
}

// result is one entry of a results file (`jointlimits-results/1`): what the
// client got back, fields not returned left out.
type result struct {
	Vector          string   `json:"vector"`
	Via             string   `json:"via"`
	Status          []int    `json:"status"`
	ViolatingFrames uint32   `json:"violating_frames"`
	SwingExcessDeg  []number `json:"swing_excess_deg,omitempty"`
	TwistExcessDeg  []number `json:"twist_excess_deg,omitempty"`
	Rotations       []number `json:"rotations,omitempty"`
	Again           *again   `json:"again,omitempty"`
}

type again struct {
	SwingExcessDeg []number `json:"swing_excess_deg"`
	TwistExcessDeg []number `json:"twist_excess_deg"`
}

// got is what the client got for v via `via`, with the clamped outputs
// evaluated again.
func got(t *testing.T, c *jointlimits.Client, v *vector, r *pb.FrameResult, via string) result {
	if r.GetError() != nil {
		t.Errorf("%s via %s: batch rejected: %v", v.name, via, r.GetError())
	}
	out := result{Vector: v.name, Via: via, ViolatingFrames: r.GetViolatingFrames(),
		SwingExcessDeg: numbers(r.GetSwingExcessDeg()), TwistExcessDeg: numbers(r.GetTwistExcessDeg()),
		Rotations: numbers(r.GetRotations())}
	for _, s := range r.GetStatus() {
		out.Status = append(out.Status, int(s))
	}
	if v.opts.Clamp && len(r.GetRotations()) > 0 {
		a, err := c.EvaluateRotations(ctxT(t), v.set.GetName(), uint32(v.frames), r.GetRotations(),
			jointlimits.EvaluateOptions{Projection: v.opts.Projection, ReportExcess: true})
		if err != nil {
			t.Errorf("%s via %s: re-evaluating the clamped outputs: %v", v.name, via, err)
		} else {
			out.Again = &again{numbers(a.GetSwingExcessDeg()), numbers(a.GetTwistExcessDeg())}
		}
	}
	return out
}

// check has the checker judge the results (results, or the stream cases'
// streamResults).
func check[R any](t *testing.T, results []R) {
	path := filepath.Join(t.TempDir(), "results.json")
	doc, err := json.Marshal(map[string]any{"format": "jointlimits-results/1", "runner": "Go client", "results": results})
	if err != nil {
		t.Fatal(err)
	}
	if err := os.WriteFile(path, doc, 0o644); err != nil {
		t.Fatal(err)
	}
	python := os.Getenv("JOINTLIMITS_PYTHON3")
	if python == "" {
		python = "python3"
	}
	cmd := exec.Command(python, filepath.Join(sourceDir(), "tests", "reference", "vector_check.py"),
		"--vectors", vectorDir(), path)
	var out bytes.Buffer
	cmd.Stdout, cmd.Stderr = &out, &out
	if err := cmd.Run(); err != nil {
		t.Errorf("the checker (%v) says:\n%s", err, out.String())
	}
}

func TestVectors(t *testing.T) {
	files := vectorFiles(t)
	if len(files) < 20 {
		t.Fatalf("only %d vector files in %s: an empty or misplaced directory must not pass", len(files), vectorDir())
	}
	c := dial(t, sharedServer(t))
	var results []result
	for _, file := range files {
		file := file
		t.Run(strings.TrimSuffix(filepath.Base(file), ".json"), func(t *testing.T) {
			v, err := loadVector(file)
			if err != nil {
				t.Fatal(err)
			}
			stored, err := c.Put(ctxT(t), v.set, 0)
			if err != nil {
				t.Fatal(err)
			}
			defer c.Delete(ctxT(t), v.set.GetName(), 0)

			r, err := c.EvaluateRotations(ctxT(t), v.set.GetName(), uint32(v.frames), v.rotations, v.opts)
			if err != nil {
				t.Fatal(err)
			}
			if r.GetLimitSetVersion() != stored.GetVersion() {
				t.Errorf("evaluated against version %d, stored %d", r.GetLimitSetVersion(), stored.GetVersion())
			}
			results = append(results, got(t, c, v, r, "Evaluate"))

			const perBatch = 7
			var batches []*pb.FrameBatch
			floats := 4 * len(v.set.GetJoints())
			for first := 0; first < v.frames; first += perBatch {
				count := min(perBatch, v.frames-first)
				batches = append(batches, jointlimits.NewBatch(v.set.GetName(), uint32(count),
					v.rotations[first*floats:(first+count)*floats], v.opts))
			}
			all := &pb.FrameResult{}
			seq := uint64(1)
			err = c.EvaluateStream(ctxT(t), batches, 3, func(part *pb.FrameResult) error {
				if part.GetSeq() != seq {
					t.Errorf("stream result seq %d, want %d", part.GetSeq(), seq)
				}
				seq++
				if part.GetLimitSetVersion() != stored.GetVersion() {
					t.Errorf("streamed against version %d", part.GetLimitSetVersion())
				}
				if part.GetError() != nil {
					all.Error = part.GetError()
				}
				all.Status = append(all.Status, part.GetStatus()...)
				all.SwingExcessDeg = append(all.SwingExcessDeg, part.GetSwingExcessDeg()...)
				all.TwistExcessDeg = append(all.TwistExcessDeg, part.GetTwistExcessDeg()...)
				all.Rotations = append(all.Rotations, part.GetRotations()...)
				all.ViolatingFrames += part.GetViolatingFrames()
				return nil
			})
			if err != nil {
				t.Fatal(err)
			}
			results = append(results, got(t, c, v, all, "Stream"))
		})
	}
	check(t, results)
}
