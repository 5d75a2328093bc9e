package jointlimits_test

import (
	"context"
	"errors"
	"math"
	"path/filepath"
	"slices"
	"strconv"
	"strings"
	"testing"
	"time"

	"google.golang.org/grpc/codes"
	healthpb "google.golang.org/grpc/health/grpc_health_v1"
	"google.golang.org/grpc/status"
	"google.golang.org/protobuf/proto"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

func axisAngle(ax, ay, az, deg float64) []float32 {
	h := deg * math.Pi / 360
	return []float32{float32(ax * math.Sin(h)), float32(ay * math.Sin(h)), float32(az * math.Sin(h)), float32(math.Cos(h))}
}

func elbow(t testing.TB, name string) *pb.LimitSet {
	t.Helper()
	set, err := jointlimits.ParseLimitSetJSON([]byte(`{"name": "elbow", "joints": [{"joint": "r_elbow",
		"ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
		"twist": {"minDeg": -80, "maxDeg": 90}}]}`))
	if err != nil {
		t.Fatal(err)
	}
	set.Name = name
	return set
}

func skeleton(t testing.TB) *pb.LimitSet {
	t.Helper()
	set, err := jointlimits.ReadLimitSetFile(filepath.Join(sourceDir(), "examples", "human_skeleton.json"))
	if err != nil {
		t.Fatal(err)
	}
	return set
}

func sameLimits(a, b *pb.LimitSet) bool {
	a, b = proto.Clone(a).(*pb.LimitSet), proto.Clone(b).(*pb.LimitSet)
	a.Version, b.Version = 0, 0
	return proto.Equal(a, b)
}

func wantCode(t *testing.T, err error, code codes.Code, op string) {
	t.Helper()
	if jointlimits.Code(err) != code {
		t.Fatalf("got %v, want code %v", err, code)
	}
	if status.Code(err) != code {
		t.Errorf("status.Code(%v) = %v, want %v", err, status.Code(err), code)
	}
	var e *jointlimits.Error
	if !errors.As(err, &e) {
		t.Fatalf("%v is not a *jointlimits.Error", err)
	}
	if op != "" && e.Op != op {
		t.Errorf("Op = %q, want %q", e.Op, op)
	}
}

func TestHealth(t *testing.T) {
	c := dial(t, sharedServer(t))
	st, err := c.Health(ctxT(t), "")
	if err != nil || st != healthpb.HealthCheckResponse_SERVING {
		t.Fatalf("Health = %v, %v", st, err)
	}
}

func TestCRUDVersionsAndErrors(t *testing.T) {
	c := dial(t, sharedServer(t))
	ctx := ctxT(t)
	set := skeleton(t)
	set.Name = "go_crud"

	v1, err := c.Put(ctx, set, 0)
	if err != nil {
		t.Fatal(err)
	}
	if v1.GetVersion() != 1 || !sameLimits(v1, set) {
		t.Fatalf("Put = version %d", v1.GetVersion())
	}
	v2, err := c.Put(ctx, set, 0)
	if err != nil || v2.GetVersion() != 2 {
		t.Fatalf("second Put = %v, %v", v2.GetVersion(), err)
	}
	got, err := c.Get(ctx, "go_crud")
	if err != nil || got.GetVersion() != 2 || !sameLimits(got, set) {
		t.Fatalf("Get = %v, %v", got, err)
	}
	if _, err := c.Put(ctx, elbow(t, "go_crud_elbow"), 0); err != nil {
		t.Fatal(err)
	}
	sets, err := c.List(ctx)
	if err != nil {
		t.Fatal(err)
	}
	var names []string
	for _, s := range sets {
		names = append(names, s.GetName())
	}
	if !slices.IsSorted(names) || !slices.Contains(names, "go_crud") || !slices.Contains(names, "go_crud_elbow") {
		t.Fatalf("List = %v", names)
	}

	_, err = c.Put(ctx, set, 1)
	wantCode(t, err, codes.FailedPrecondition, "PutLimitSet")
	if v3, err := c.Put(ctx, set, 2); err != nil || v3.GetVersion() != 3 {
		t.Fatalf("CAS Put = %v, %v", v3, err)
	}
	_, err = c.Delete(ctx, "go_crud", 2)
	wantCode(t, err, codes.FailedPrecondition, "DeleteLimitSet")
	if v, err := c.Delete(ctx, "go_crud", 3); err != nil || v != 3 {
		t.Fatalf("Delete = %v, %v", v, err)
	}
	_, err = c.Get(ctx, "go_crud")
	wantCode(t, err, codes.NotFound, "GetLimitSet")
	_, err = c.Delete(ctx, "go_crud", 0)
	wantCode(t, err, codes.NotFound, "DeleteLimitSet")
	if _, err := c.Delete(ctx, "go_crud_elbow", 0); err != nil {
		t.Fatal(err)
	}
}

func TestInvalidNamesAndLimits(t *testing.T) {
	c := dial(t, sharedServer(t))
	ctx := ctxT(t)
	_, err := c.Put(ctx, elbow(t, "no spaces"), 0)
	wantCode(t, err, codes.InvalidArgument, "PutLimitSet")
	_, err = c.Get(ctx, "../etc")
	wantCode(t, err, codes.InvalidArgument, "GetLimitSet")

	bad, err := jointlimits.ParseLimitSetJSON([]byte(`{"name": "go_bad", "joints": [{"joint": "knee",
		"polygon": {"vertices": [{"polarDeg": 30, "azimuthDeg": 0}, {"polarDeg": 30, "azimuthDeg": 120}]}}]}`))
	if err != nil {
		t.Fatal(err)
	}
	_, err = c.Put(ctx, bad, 0)
	wantCode(t, err, codes.InvalidArgument, "PutLimitSet")
	if !strings.Contains(err.Error(), "knee") {
		t.Errorf("error %q does not name the joint", err)
	}
	_, err = c.Get(ctx, "go_bad")
	wantCode(t, err, codes.NotFound, "")
}

func TestParseLimitSetJSON(t *testing.T) {
	if _, err := jointlimits.ParseLimitSetJSON([]byte(`{"name": "x", "jionts": []}`)); err == nil {
		t.Fatal("unknown field accepted")
	}
	if _, err := jointlimits.ReadLimitSetFile("/nonexistent/limits.json"); err == nil {
		t.Fatal("missing file accepted")
	}
	set := skeleton(t)
	data, err := jointlimits.LimitSetJSON(set)
	if err != nil {
		t.Fatal(err)
	}
	again, err := jointlimits.ParseLimitSetJSON(data)
	if err != nil || !sameLimits(again, set) {
		t.Fatalf("round trip: %v", err)
	}
}

// Closed-form cases of the README's elbow (ellipse 10 x 145, twist [-80, 90]).
func TestEvaluateClosedForm(t *testing.T) {
	c := dial(t, sharedServer(t))
	ctx := ctxT(t)
	if _, err := c.Put(ctx, elbow(t, "go_cf"), 0); err != nil {
		t.Fatal(err)
	}
	var rot []float32
	rot = append(rot, 0, 0, 0, 1)                   // 0 identity
	rot = append(rot, axisAngle(1, 0, 0, 90)...)    // 1 inside 145
	rot = append(rot, axisAngle(0, 1, 0, 90)...)    // 2 80 past 10
	rot = append(rot, axisAngle(0, 0, 1, 100)...)   // 3 twist 10 past 90
	rot = append(rot, axisAngle(0, 0, 1, -120)...)  // 4 twist 40 past -80
	rot = append(rot, 0, 0, 0, 2)                   // 5 renormalized
	rot = append(rot, 0, 0, 0, 0)                   // 6 invalid
	rot = append(rot, float32(math.NaN()), 0, 0, 1) // 7 invalid
	r, err := c.EvaluateRotations(ctx, "go_cf", 8, rot, jointlimits.EvaluateOptions{Clamp: true, ReportExcess: true})
	if err != nil {
		t.Fatal(err)
	}
	st := r.GetStatus()
	if len(st) != 8 || len(r.GetRotations()) != 32 || len(r.GetSwingExcessDeg()) != 8 {
		t.Fatalf("sizes: %d %d %d", len(st), len(r.GetRotations()), len(r.GetSwingExcessDeg()))
	}
	wantStatus := []byte{0, 0, jointlimits.SwingOutside, jointlimits.TwistOutside, jointlimits.TwistOutside, jointlimits.Renormalized}
	for i, w := range wantStatus {
		if st[i] != w {
			t.Errorf("status[%d] = %d, want %d", i, st[i], w)
		}
	}
	for _, i := range []int{6, 7} {
		if st[i]&jointlimits.InvalidInput == 0 {
			t.Errorf("status[%d] = %d, want the invalid bit", i, st[i])
		}
		if r.GetSwingExcessDeg()[i] != 0 || math.Abs(float64(r.GetRotations()[4*i+3])-1) > 1e-6 {
			t.Errorf("invalid input %d: excess %v, clamped w %v", i, r.GetSwingExcessDeg()[i], r.GetRotations()[4*i+3])
		}
	}
	near := func(what string, got float32, want float64, tol float64) {
		if math.Abs(float64(got)-want) > tol {
			t.Errorf("%s = %v, want %v", what, got, want)
		}
	}
	near("swing excess 2", r.GetSwingExcessDeg()[2], 80, 1e-3)
	near("twist excess 3", r.GetTwistExcessDeg()[3], 10, 1e-3)
	near("twist excess 4", r.GetTwistExcessDeg()[4], 40, 1e-3)
	for k, w := range axisAngle(0, 1, 0, 10) {
		near("clamped 2", r.GetRotations()[8+k], float64(w), 1e-5)
	}
	for k, w := range axisAngle(0, 0, 1, 90) {
		near("clamped 3", r.GetRotations()[12+k], float64(w), 1e-5)
	}
	for k, w := range axisAngle(0, 0, 1, -80) {
		near("clamped 4", r.GetRotations()[16+k], float64(w), 1e-5)
	}
	if r.GetViolatingFrames() != 3 {
		t.Errorf("violating frames = %d, want 3", r.GetViolatingFrames())
	}
	if _, err := c.Delete(ctx, "go_cf", 0); err != nil {
		t.Fatal(err)
	}
}

func TestEvaluateErrors(t *testing.T) {
	c := dial(t, sharedServer(t))
	ctx := ctxT(t)
	if _, err := c.Put(ctx, elbow(t, "go_err"), 0); err != nil {
		t.Fatal(err)
	}
	one := []float32{0, 0, 0, 1}
	_, err := c.EvaluateRotations(ctx, "go_no_such_set", 1, one, jointlimits.EvaluateOptions{})
	wantCode(t, err, codes.NotFound, "Evaluate")
	_, err = c.EvaluateRotations(ctx, "go_err", 2, one, jointlimits.EvaluateOptions{})
	wantCode(t, err, codes.InvalidArgument, "Evaluate")
	_, err = c.EvaluateRotations(ctx, "bad name", 1, one, jointlimits.EvaluateOptions{})
	wantCode(t, err, codes.InvalidArgument, "Evaluate")
	if _, err := c.Delete(ctx, "go_err", 0); err != nil {
		t.Fatal(err)
	}
}

func TestUnreachableAndDeadlines(t *testing.T) {
	addr := "127.0.0.1:" + itoa(freePort(t))
	c, err := jointlimits.Dial(addr)
	if err != nil {
		t.Fatal(err)
	}
	defer c.Close()
	_, err = c.List(ctxT(t))
	wantCode(t, err, codes.Unavailable, "ListLimitSets")
	if _, err := c.Health(ctxT(t), ""); jointlimits.Code(err) != codes.Unavailable {
		t.Errorf("Health: %v", err)
	}
	// The caller's deadline.
	ctx, cancel := context.WithTimeout(context.Background(), time.Nanosecond)
	defer cancel()
	time.Sleep(time.Millisecond)
	live := dial(t, sharedServer(t))
	_, err = live.List(ctx)
	wantCode(t, err, codes.DeadlineExceeded, "ListLimitSets")
	if _, err := jointlimits.Dial(""); jointlimits.Code(err) != codes.InvalidArgument {
		t.Errorf("Dial(\"\") = %v", err)
	}
}

func TestSeededServer(t *testing.T) {
	s := startServer(t, true)
	c := dial(t, s)
	got, err := c.Get(ctxT(t), "human_skeleton")
	if err != nil || !sameLimits(got, skeleton(t)) {
		t.Fatalf("Get = %v", err)
	}
	identity := make([]float32, 0, 4*len(got.GetJoints()))
	for range got.GetJoints() {
		identity = append(identity, 0, 0, 0, 1)
	}
	r, err := c.EvaluateRotations(ctxT(t), "human_skeleton", 1, identity, jointlimits.EvaluateOptions{})
	if err != nil || r.GetViolatingFrames() != 0 {
		t.Fatalf("identity: %v %v", r, err)
	}
}

func itoa(n int) string { return strconv.Itoa(n) }
